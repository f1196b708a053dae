import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { downloadName, slug } from "../src/study/download";

describe("download names", () => {
  test("the study's id and name, then the plot", () => {
    assert.equal(downloadName("history", { id: 12, name: "Knee test #2 (ATRIAS)" }), "study_12_knee_test_2_atrias_history");
    assert.equal(downloadName("importance", null), "importance");
  });
  test("a name with nothing to keep still names the file", () => {
    assert.equal(slug("✓✓"), "study");
    assert.equal(slug("Überprüfung"), "uberprufung");
    assert.equal(slug("x".repeat(100)).length, 40);
  });
});
