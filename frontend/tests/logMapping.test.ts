import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { channelText, checkLines, mappingRows } from "../src/study/logMapping";
import type { LogMapping } from "../src/api-types";

const mapping: LogMapping = {
  t: { variable: "atrias.t", unit: "s" },
  com_x: { topic: "/atrias/odom", field: "pose.pose.position.x", variable: "atrias.com_x", unit: "m" },
  com_z: { variable: "log", column: 2, unit: "mm" },
  pitch: { topic: "/imu", field: "data[0]", unit: "deg", sign: -1 },
  foot_z_left: { topic: "/feet", field: "data[0]", unit: "m" },
  foot_z_right: { topic: "/feet", field: "data[1]", unit: "m" },
  contact_left: { topic: "/force/l", field: "wrench.force.z", unit: "N", threshold: 50 },
  contact_right: { topic: "/contact/r", field: "data", unit: "1" },
};

describe("channelText: where a column is read from", () => {
  test("a bag's topic and field, a .mat variable, both, a matrix column", () => {
    assert.equal(channelText(mapping.com_x), "/atrias/odom pose.pose.position.x | atrias.com_x [m]");
    assert.equal(channelText(mapping.com_z), "log(:, 2) [mm]");
    assert.equal(channelText(mapping.t), "atrias.t [s]");
  });
  test("units, a flipped sign, contacts as a force or a flag, nothing", () => {
    assert.equal(channelText(mapping.pitch), "/imu data[0] [deg, sign flipped]");
    assert.equal(channelText(mapping.contact_left), "/force/l wrench.force.z [force over 50 N]");
    assert.equal(channelText(mapping.contact_right), "/contact/r data [flag]");
    assert.equal(channelText(null), "not mapped");
  });
  test("every column in the scorer's order", () => {
    assert.deepEqual(mappingRows({ ...mapping, contact_left: null, contact_right: null }).map(([c]) => c),
      ["t", "com_x", "com_z", "pitch", "foot_z_left", "foot_z_right", "contact_left", "contact_right"]);
    assert.equal(mappingRows({ ...mapping, t: null })[0][1], "not mapped");
  });
});

describe("checkLines: a sample log's report", () => {
  test("taken: the verdict and what was found", () => {
    assert.deepEqual(checkLines({ format: "mcap", ok: true, samples: 3208, seconds: 3.207,
      found: [{ column: "pitch", source: "/atrias/odom pose.pose.orientation", samples: 3208, min: -0.000255, max: 0.1192 }] }), [
      "mcap: the scorer takes it (3208 samples, 3.21 s)",
      "found pitch: /atrias/odom pose.pose.orientation (3208 samples, -0.0002550 to 0.1192)",
    ]);
  });
  test("refused: the server's message and what is missing", () => {
    assert.deepEqual(checkLines({ format: "mat5", ok: false, error: "the .mat file has no variable atrias.pitch",
      missing: [{ column: "pitch", problem: "the .mat file has no variable atrias.pitch" }] }), [
      "mat5: refused: the .mat file has no variable atrias.pitch",
      "missing pitch: the .mat file has no variable atrias.pitch",
    ]);
  });
});
