import assert from "node:assert/strict";
import { readFileSync, readdirSync } from "node:fs";
import { describe, test } from "node:test";
import { FELL, INK, MUTED, WALKED } from "../src/study/palette";
import { COMPARE_COLOURS } from "../src/study/compare";

// Run from frontend/ (npm test): the sources, and the server's report, read as text.
const STUDY = "src/study";

describe("one palette", () => {
  test("no plot writes the walked or fell colour itself", () => {
    for (const file of readdirSync(STUDY).filter((f) => f.endsWith(".ts") && f !== "palette.ts")) {
      const text = readFileSync(`${STUDY}/${file}`, "utf8").toLowerCase();
      for (const colour of [WALKED, FELL, "#27ae60"]) assert.ok(!text.includes(colour), `${file} writes ${colour}`);
    }
  });

  test("the study's own line in a comparison is the walked colour", () => {
    assert.equal(COMPARE_COLOURS[0], WALKED);
    assert.equal(new Set(COMPARE_COLOURS).size, 5);
  });

  test("the server's report uses the same colours", () => {
    const report = readFileSync("../backend/dogbo/studies/report.py", "utf8");
    const m = /^WALKED, FELL, INK, MUTED = "(#\w+)", "(#\w+)", "(#\w+)", "(#\w+)"$/m.exec(report);
    assert.ok(m, "report.py names its four colours on one line");
    assert.deepEqual(m!.slice(1), [WALKED, FELL, INK, MUTED]);
  });
});
