import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { ApiError } from "../src/api";
import { duration, etaText } from "../src/study/eta";
import { errorText, fmt } from "../src/ui";

describe("fmt", () => {
  test("2 decimals by default, or as asked", () => {
    assert.equal(fmt(0.3712), "0.37");
    assert.equal(fmt(-2.46, 1), "-2.5");
    assert.equal(fmt(0), "0.00");
  });
  test("no decimals from 1000 on", () => {
    assert.equal(fmt(1234.56), "1235");
    assert.equal(fmt(-1000), "-1000");
    assert.equal(fmt(999.994), "999.99");
  });
  test("a dash for no number", () => {
    assert.equal(fmt(null), "–");
    assert.equal(fmt(undefined), "–");
    assert.equal(fmt(Number.NaN), "–");
  });
});

describe("errorText", () => {
  test("says what a refusal means", () => {
    assert.equal(errorText(new ApiError(409, "trial 3 is completed")), "Not done: trial 3 is completed");
    assert.equal(errorText(new ApiError(401, "no session")), "Your session has ended: sign in again.");
    assert.equal(errorText(new ApiError(403, "needs operate")), "Not allowed: needs operate");
    assert.equal(errorText(new ApiError(422, "K_pt is out of bounds")), "K_pt is out of bounds");
  });
  test("any other error by its message", () => {
    assert.equal(errorText(new Error("boom")), "boom");
    assert.equal(errorText("plain"), "plain");
  });
});

describe("a grid build's time left", () => {
  test("seconds, minutes, hours", () => {
    assert.equal(duration(0.2), "1 s");
    assert.equal(duration(59.4), "59 s");
    assert.equal(duration(90), "2 min");
    assert.equal(duration(3600), "1 h 0 min");
    assert.equal(duration(7260), "2 h 1 min");
  });
  test("nothing before the build has a rate", () => {
    assert.equal(etaText({}), "");
    assert.equal(etaText({ eta_s: 30, points_per_s: 0 }), "");
    assert.equal(etaText({ eta_s: null, points_per_s: 12 }), "");
  });
});
