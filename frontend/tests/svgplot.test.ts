import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { costColour, costDomain, path, scale, tickText } from "../src/study/svgplot";

describe("scales", () => {
  test("linear: the domain onto the range, round ticks inside it", () => {
    const x = scale([0, 10], 0, 100);
    assert.equal(x(5), 50);
    assert.deepEqual(x.ticks, [0, 2, 4, 6, 8, 10]);
    assert.equal(x.log, false);
  });
  test("linear over an empty domain: padded by 10%", () => {
    const x = scale([5, 5], 0, 100);
    assert.equal(x(4.5), 0);
    assert.equal(x(5.5), 100);
  });
  test("cost: log(1 + cost), a prediction below 0 at 0, decades as ticks when there are many", () => {
    const y = scale([0, 100], 0, 1, true);
    assert.equal(y(0), 0);
    assert.equal(y(100), 1);
    assert.equal(y(-3), 0);
    assert.equal(y(Math.sqrt(101) - 1), 0.5);
    assert.deepEqual(y.ticks, [0, 1, 10, 100]);
  });
});

describe("tick labels", () => {
  test("3 significant digits, whole from 100, exponents at the extremes", () => {
    assert.deepEqual([0, 1.23456, 0.5, 250.4, 12345, 0.005].map(tickText), ["0", "1.23", "0.5", "250", "1e+4", "5e-3"]);
  });
});

describe("paths and colours", () => {
  test("a polyline breaks at a missing point", () => {
    assert.equal(path([[0, 1], [2.25, 3], null, [4, 5], [6, 7]]), "M0.0,1.0L2.3,3.0M4.0,5.0L6.0,7.0");
  });
  test("green through yellow to red", () => {
    assert.equal(costColour(0), "rgb(39,174,96)");
    assert.equal(costColour(0.5), "rgb(241,196,15)");
    assert.equal(costColour(1), "rgb(192,57,43)");
    assert.equal(costColour(2), "rgb(192,57,43)");
  });
});

describe("a cost axis's domain", () => {
  test("from 0 when the lowest cost is under 1, else a little under it; a little over the highest", () => {
    assert.deepEqual(costDomain([0.6, 97.5]), [0, 97.5 * 1.15 + 0.1]);
    assert.deepEqual(costDomain([3.6, 4.8, NaN]), [3.6 / 1.2, 4.8 * 1.15 + 0.1]);
    assert.deepEqual(costDomain([-2, 5]), [0, 5 * 1.15 + 0.1]); // a prediction under 0 sits at 0
  });
  test("no finite cost: 0 to 100", () => {
    assert.deepEqual(costDomain([]), [0, 100]);
    assert.deepEqual(costDomain([Infinity]), [0, 100]);
  });
});
