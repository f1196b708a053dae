import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { type FormValues, boundValue, durationText, formProblems, serverProblems, shownBound } from "../src/pages/studyForm";

const ok: FormValues = {
  name: "knee test", seconds: "30", budget: "20", fallRisk: "10", neighbourhood: "120", initial: "0", seed: "0",
  newGrid: true, gridSize: "1000", gridSeconds: "3.5", gridVariants: "8", lower: [0, -1], upper: [1, 1],
  spaceLower: [0, -1], spaceUpper: [1, 1], names: ["k", "theta_des"], baselines: "",
};

describe("the study form", () => {
  test("bounds shown at six significant digits, sent exact while left as shown", () => {
    assert.equal(shownBound(-0.39269908169872414), "-0.392699");
    assert.equal(shownBound(1.25), "1.25");
    assert.equal(boundValue("-0.392699", -0.39269908169872414), -0.39269908169872414);
    assert.equal(boundValue("-0.3", -0.39269908169872414), -0.3);
  });
  test("a form with nothing wrong has no problem", () => {
    assert.deepEqual(formProblems(ok), {});
  });
  test("every problem at its own field", () => {
    const p = formProblems({ ...ok, name: " ", budget: "0", gridSize: "1.5", lower: [0.5, -2], upper: [0.4, 1], fallRisk: "0",
      baselines: "3" });
    assert.deepEqual(Object.keys(p).sort(), ["baselines", "fall_risk", "grid_size", "lo_0", "lo_1", "name", "trial_budget"]);
    assert.match(p.lo_0, /k: the lower bound must be under the upper/);
    assert.match(p.lo_1, /theta_des: at least -1/);
    assert.match(p.baselines, /known controller 1: 2 numbers separated by commas \(k, theta_des\)/);
    assert.match(formProblems({ ...ok, baselines: "0.5,0; 0.5,3" }).baselines, /known controller 2: theta_des = 3 is outside the safe box/);
    assert.deepEqual(formProblems({ ...ok, newGrid: false, gridSize: "0" }), {}); // an existing grid: its size is not asked
  });
  test("the server's problems at the fields they name", () => {
    assert.deepEqual(serverProblems(["grid.size: Input should be less than or equal to 1000000", "safe_upper.3: too big",
      "name: taken", "something else"]),
    { grid_size: "Input should be less than or equal to 1000000", hi_3: "too big", name: "taken", form: "something else" });
  });
  test("build times in words", () => {
    assert.equal(durationText(40.2), "about 40 s");
    assert.equal(durationText(1571), "about 26 min");
    assert.equal(durationText(9000), "about 2.5 h");
  });
});
