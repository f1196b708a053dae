import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { boundedCost, costHelp, fmtParam, gridWindowHelp, predictionHelp, previewSpan } from "../src/numbers";

describe("fmtParam: 3 significant digits or 0.2% of the range, whichever is finer", () => {
  test("a gain in [0, 1]: the range asks for 3 decimals", () => {
    assert.equal(fmtParam(0.5, 0, 1), "0.500");
    assert.equal(fmtParam(0.123456, 0, 1), "0.123");
  });
  test("a large gain: no decimals, the value's digits are enough", () => {
    assert.equal(fmtParam(-1000, -2000, 0), "-1000");
    assert.equal(fmtParam(-1234.5678, -2000, 0), "-1235");
  });
  test("3 significant digits where the range is coarser", () => {
    assert.equal(fmtParam(12.345, 0, 100), "12.3");
    assert.equal(fmtParam(0.012345, 0, 1), "0.0123");
  });
  test("a narrow range asks for more decimals than the value", () => {
    assert.equal(fmtParam(0.5, 0.49, 0.51), "0.50000");
  });
  test("an empty range falls back on the value's own scale, then on 1e-3", () => {
    assert.equal(fmtParam(2, 2, 2), "2.000");
    assert.equal(fmtParam(0, 0, 0), "0.000");
  });
  test("at most 8 decimals", () => {
    assert.equal(fmtParam(1e-9, 0, 1e-9), "0.00000000");
  });
  test("the unit after a space", () => {
    assert.equal(fmtParam(12.345, 0, 100, "N m/rad"), "12.3 N m/rad");
    assert.equal(fmtParam(0.3, 0, 1, ""), "0.300");
  });
});

describe("the numbers' help texts", () => {
  test("the grid window names its seconds", () => {
    assert.match(gridWindowHelp(2), /simulated for 2 s from standing/);
    assert.match(gridWindowHelp(null), /simulated for a few s/);
  });
  test("the simulation cost adds the cost of transport; the hardware cost does not", () => {
    assert.match(costHelp("simulation"), /plus the cost of transport/);
    assert.ok(!costHelp("hardware").includes("cost of transport"));
    assert.match(costHelp("hardware"), /a fall costs 100 minus the distance walked/);
  });
  test("the prediction says how the model was fitted", () => {
    assert.match(predictionHelp("hardware", true), /the median .* log\(1 \+ cost\)/);
    assert.match(predictionHelp("hardware", false), /posterior mean .* one standard deviation/);
    assert.ok(!predictionHelp("hardware", true).includes("posterior mean"));  // one statistic, named once
  });
  test("a predicted cost stays within what a cost can be, and says when it was clamped", () => {
    assert.deepEqual(boundedCost(4.2), { value: 4.2, clamped: false });
    assert.deepEqual(boundedCost(1596), { value: 100, clamped: true });
    assert.deepEqual(boundedCost(-3), { value: 0, clamped: true });
  });
});

describe("previewSpan: what the preview's phi covers", () => {
  test("the whole trial when the preview ran it all", () => {
    assert.equal(previewSpan(30, 30), "over the whole 30 s trial");
    assert.equal(previewSpan(undefined, 30), "over the whole 30 s trial");
  });
  test("the part it ran when it fell or its profile ended first", () => {
    assert.equal(previewSpan(15, 30), "over the 15.0 s it ran, of the 30 s trial");
  });
});
