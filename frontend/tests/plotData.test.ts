import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { readFileSync } from "node:fs";
import { PARALLEL_AXES, SCORED, bestCostLabel, bestSoFar, defaultParallelAxes, gridPhiCost, mismatch, outcomes, scoredTrials, trialPhiCost }
  from "../src/study/plotData";
import { fell, trial, walked } from "./trials";

// Trial 1 fell, 2 and 4 walked (4 without phi_sim, a manual trial's), 3 is still proposed, 5 was abandoned, 6 aborted
// and scored as a fall (it counts, as on the server).
const trials = [
  trial({ id: 6, status: "aborted", fell: true, cost: 99.1, abort_outcome: "fell", params: [0.2, -1200] }),
  walked(4, 1.2, { params: [0.4, -900], phi_hw_comparable: 4.1 }),
  fell(1, 97.5, { params: [0.1, -1500], proposal: { phi_sim: 0.2 }, phi_hw_comparable: -0.4 }),
  trial({ id: 3, status: "proposed", proposal: { phi_sim: 3.3 } }),
  walked(2, 0.8, { params: [0.3, -1000], proposal: { phi_sim: 6.3 }, phi_hw_comparable: 5.2 }),
  trial({ id: 5, status: "aborted", fell: null, cost: null }),
];
const scored = scoredTrials(trials);

describe("the scored trials", () => {
  test("completed or aborted with a cost, in number order", () => {
    assert.deepEqual(scored.map((t) => t.number), [1, 2, 4, 6]);
  });
  test("the server's rule (trials/lifecycle.py SCORED)", () => {
    const lifecycle = readFileSync("../backend/dogbo/trials/lifecycle.py", "utf8");
    assert.match(lifecycle, /^SCORED = frozenset\(\{S\.COMPLETED, S\.ABORTED\}\)$/m);
    assert.deepEqual([...SCORED], ["completed", "aborted"]);
  });
  test("walked and fell apart", () => {
    assert.deepEqual(outcomes(scored).map(([name, some, isFall]) => [name, some.map((t) => t.number), isFall]),
      [["walked", [2, 4], false], ["fell", [1, 6], true]]);
  });
});

describe("best cost so far", () => {
  test("the lowest cost up to each trial", () => {
    assert.deepEqual(bestSoFar(scored), [[1, 97.5], [2, 0.8], [4, 0.8], [6, 0.8]]);
  });
  test("in words", () => {
    assert.equal(bestCostLabel(scored), "best cost 0.80 after 4 trials");
    assert.equal(bestCostLabel([]), "best cost none after 0 trials");
  });
});

describe("phi against cost", () => {
  test("the trials with phi_sim, as [phi_sim, cost, trial]", () => {
    assert.deepEqual(trialPhiCost(scored), [[0.2, 97.5, 1], [6.3, 0.8, 2]]);
  });
  test("the grid's points, fell and walked apart", () => {
    const grid = { indices: [0, 1, 2], params: [[0], [1], [2]], phi: [0.1, 5.5, 7.0], cost: [99.0, 1.4, 0.6], fell: [true, false, false] };
    assert.deepEqual(gridPhiCost(grid), { fell: [[0.1, 99.0]], walked: [[5.5, 1.4], [7.0, 0.6]] });
  });
});

describe("parallel coordinates", () => {
  test("every axis of a small space; the widest spread of a large one", () => {
    assert.deepEqual(defaultParallelAxes(scored, [0, -2000], [1, 0]), [0, 1]);
    const lower = Array(50).fill(0), upper = Array(50).fill(1);
    // Parameters 7, 20, ... 42 spread over the box; the others stay at the centre.
    const spread = [7, 20, 21, 30, 33, 35, 40, 41, 42, 49];
    const trials = [0, 1, 2, 3].map((k) => walked(k + 1, 1, { params: lower.map((_, i) => (spread.includes(i) ? (i === 49 ? 0.1 * (k % 2) : k / 3) : 0.5)) }));
    const axes = defaultParallelAxes(trials, lower, upper);
    assert.equal(axes.length, PARALLEL_AXES);
    assert.deepEqual(axes, [7, 20, 21, 30, 33, 35, 40, 41, 42]); // 49 spreads least of those that do
  });
});

describe("phi simulated against phi on the robot", () => {
  test("the trials with both, on a square of whole numbers around them and [0, 1]", () => {
    const m = mismatch(scored);
    assert.deepEqual(m.trials.map((t) => t.number), [1, 2]);
    assert.equal(m.lo, -1);
    assert.equal(m.hi, 7);
  });
  test("no such trial: the unit square", () => {
    const m = mismatch([walked(1, 0.5)]);
    assert.deepEqual([m.trials.length, m.lo, m.hi], [0, 0, 1]);
  });
});
