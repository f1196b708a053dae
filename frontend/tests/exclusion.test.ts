import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { counts, exclusionAction, exclusionWarnings } from "../src/study/exclusion";
import { isScored } from "../src/study/plotData";
import { bestCostLabel, bestSoFar } from "../src/study/plotData";
import { fell, trial, walked } from "./trials";

const flag = { rule: "speed_tracking", message: "the 10 steps track the target speed within 2.5e-16 m/s (RMS)" };
// Trial 2 is a flagged result the server holds out; trial 4 an operator excluded; trial 3 an operator included.
const held = walked(2, 1e-15, { flags: [flag], excluded: true, exclusion_by: null, exclusion_reason: "held out: flagged" });
const dropped = walked(4, 0.2, { excluded: true, exclusion_by: "ops", exclusion_reason: "cable snagged" });
const accepted = walked(3, 0.5, { flags: [flag], excluded: false, exclusion_by: "ops", exclusion_reason: "checked the video" });
const scored = [fell(1, 97.5), held, accepted, dropped, walked(5, 0.7)];

describe("an excluded trial is never the best", () => {
  test("the best so far skips excluded trials", () => {
    assert.deepEqual(bestSoFar(scored), [[1, 97.5], [3, 0.5], [5, 0.5]]);
  });
  test("in words, with how many are excluded", () => {
    assert.equal(bestCostLabel(scored), "best cost 0.50 after 5 trials (2 excluded)");
    assert.equal(bestCostLabel([held]), "best cost none after 1 trials (1 excluded)");
  });
  test("what counts for the model", () => {
    assert.deepEqual(scored.map(counts), [true, false, true, false, true]);
    assert.equal(isScored(trial({ id: 9, status: "running", cost: null })), false);
    assert.equal(isScored(trial({ id: 9, status: "aborted", fell: true, cost: 98 })), true);
  });
});

describe("the card's flags and exclusion", () => {
  test("a flagged result held out by the server", () => {
    assert.deepEqual(exclusionWarnings(held), [
      "Flagged (speed_tracking): the 10 steps track the target speed within 2.5e-16 m/s (RMS).",
      "Held out of the model and the best cost until an operator includes it: the result is flagged.",
    ]);
    assert.deepEqual(exclusionAction(held)?.label, "Include in the model…");
    assert.equal(exclusionAction(held)?.excluded, false);
  });
  test("an operator's exclusion and inclusion", () => {
    assert.deepEqual(exclusionWarnings(dropped), ["Excluded from the model and the best cost by ops: cable snagged."]);
    assert.deepEqual(exclusionWarnings(accepted).slice(1), ["Included in the model by ops: checked the video."]);
    assert.equal(exclusionAction(accepted)?.label, "Exclude from the model…");
    assert.equal(exclusionAction(accepted)?.excluded, true);
  });
  test("nothing for an unflagged, included trial, and no button for an unscored one", () => {
    assert.deepEqual(exclusionWarnings(walked(6, 0.4)), []);
    assert.equal(exclusionAction(trial({ id: 7, status: "proposed" })), null);
  });
});
