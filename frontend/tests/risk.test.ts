import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { approvalCautions, approveLabels, fallRiskText, overLimit, parseFallRiskPercent, fallPercent, limitPercent, percent, previewEffect,
  riskWarning, statusLabel, walkDetails, walkPrediction } from "../src/study/risk";
import { trial } from "./trials";

const walk = (fields: Record<string, unknown> = {}) => ({
  probability: 0.93, limit: 0.9, over_limit: false, reason: "7 of 8 table variants walked; nearby robot trials: 2 walked, 0 fell",
  table: { walked: 7, variants: 8 }, nearby: { walked: 2.0, fell: 0.0 }, preview: null, probability_before_preview: null,
  trial_runs: null, ...fields,
});
const proposed = (fields: Record<string, unknown>) => trial({ id: 3, status: "proposed", actions: ["approve", "reject"], ...fields });

describe("walkPrediction: proposal.walk as the card reads it", () => {
  test("absent on manual, baseline and older trials", () => {
    assert.equal(walkPrediction({}), null);
    assert.equal(walkPrediction({ walk: null }), null);
    assert.equal(walkPrediction({ walk: { reason: "no probability" } }), null);
  });
  test("read whole", () => {
    assert.deepEqual(walkPrediction({ walk: walk() }), walk());
  });
  test("the table as all its runs", () => {
    const w = walkPrediction({ walk: walk({ table: { walked: 9, runs: 9 } }) })!;
    assert.deepEqual(w.table, { walked: 9, runs: 9 });
    assert.match(walkDetails(w), /9 of its 9 simulated runs walked/);
    assert.match(walkDetails(walkPrediction({ walk: walk() })!), /7 of 8 model variants walked/);
  });
  test("a table without variants, no limit", () => {
    const w = walkPrediction({ walk: walk({ table: null, limit: null }) })!;
    assert.equal(w.table, null);
    assert.equal(w.limit, null);
    assert.equal(overLimit(w), false);
    assert.match(walkDetails(w), /sets no limit/);
  });
});

describe("percentages", () => {
  test("never rounded to a certainty", () => {
    assert.equal(percent(0.93), "93%");
    assert.equal(percent(0.996), "> 99%");
    assert.equal(percent(1), "100%");
    assert.equal(percent(0.004), "< 1%");
    assert.equal(percent(0), "0%");
  });
  test("a fall over the limit never reads as within it", () => {
    assert.equal(fallPercent(0.39, 1 - 0.9), "39%");
    assert.equal(fallPercent(0.102, 0.1), "10.2%");
    assert.equal(fallPercent(0.05, 1 - 0.999), "5%");
    assert.equal(fallPercent(0.004, 1 - 0.999), "0.4%");
    assert.equal(fallPercent(0.996, 0.1), "> 99%");
    assert.equal(limitPercent(1 - 0.999), "0.1%");
  });
});

describe("the risk warning", () => {
  test("none within the limit", () => {
    assert.equal(riskWarning(walkPrediction({ walk: walk() })!), null);
  });
  test("a tiny limit", () => {
    assert.equal(riskWarning(walkPrediction({ walk: walk({ probability: 0.95, limit: 0.999 }) })!),
      "Over the study's risk limit: predicted fall 5% > 0.1% allowed.");
  });
  test("under the limit: the predicted fall against the allowed one", () => {
    assert.equal(riskWarning(walkPrediction({ walk: walk({ probability: 0.61 }) })!),
      "Over the study's risk limit: predicted fall 39% > 10% allowed.");
  });
  test("no candidate left meets it", () => {
    assert.equal(riskWarning(walkPrediction({ walk: walk({ probability: 0.61, over_limit: true }) })!),
      "Over the study's risk limit: predicted fall 39% > 10% allowed; no candidate left meets the limit (this is the safest one left).");
  });
  test("only its preview took it under the limit: said so, not that no candidate meets it", () => {
    assert.equal(riskWarning(walkPrediction({ walk: walk({ probability: 0.61, over_limit: true, preview: "fell", probability_before_preview: 0.95 }) })!),
      "Over the study's risk limit: predicted fall 39% > 10% allowed: the simulated preview fell (95% before it).");
    assert.match(riskWarning(walkPrediction({ walk: walk({ probability: 0.5, over_limit: true, preview: "fell", probability_before_preview: 0.8 }) })!)!,
      /no candidate left meets the limit/);
  });
  test("the preview's effect once known", () => {
    assert.equal(previewEffect(walkPrediction({ walk: walk() })!), null);
    assert.equal(previewEffect(walkPrediction({ walk: walk({ preview: "fell", probability: 0.61, probability_before_preview: 0.95 }) })!),
      "preview fell: 95% → 61%");
    const robust = walkPrediction({ walk: walk({ preview: "fell", probability: 0.62, probability_before_preview: 0.95,
      trial_runs: { walked: 3, of: 9 } }) })!;
    assert.equal(previewEffect(robust), "preview walked on 3 of 9 runs: 95% → 62%");
    assert.equal(riskWarning(robust),
      "Over the study's risk limit: predicted fall 38% > 10% allowed: the simulated preview walked on 3 of 9 runs (95% before it).");
    assert.match(walkDetails(robust), /walked on 3 of 9 runs: the model and 8 variants/);
  });
});

describe("Approve: a second click while the preview simulates or over the limit", () => {
  test("one click when the preview is done, failed (said on the button) or none", () => {
    for (const [status, label] of [["done", "Approve"], ["failed", "Approve (preview failed)"], ["none", "Approve"]]) {
      const t = proposed({ preview_status: status, proposal: { walk: walk() } });
      assert.deepEqual(approvalCautions(t), []);
      assert.deepEqual(approveLabels(t, []), { label, confirm: null });
    }
  });
  test("the preview still simulating", () => {
    const t = proposed({ preview_status: "pending" });
    const c = approvalCautions(t);
    assert.deepEqual(c.map((x) => x.kind), ["preview"]);
    assert.match(c[0].line, /^Preview still simulating/);
    assert.deepEqual(approveLabels(t, c), { label: "Approve without preview", confirm: "Click again to approve before the preview finishes" });
  });
  test("over the limit", () => {
    const t = proposed({ preview_status: "done", proposal: { walk: walk({ probability: 0.61, over_limit: true }) } });
    const c = approvalCautions(t);
    assert.deepEqual(c.map((x) => x.kind), ["risk"]);
    assert.match(c[0].line, /predicted fall 39% > 10% allowed/);
    assert.deepEqual(approveLabels(t, c), { label: "Approve over the risk limit", confirm: "Click again to approve over the risk limit" });
  });
  test("both, each named", () => {
    const t = proposed({ preview_status: "pending", proposal: { walk: walk({ probability: 0.5 }) } });
    const c = approvalCautions(t);
    assert.deepEqual(c.map((x) => x.kind), ["preview", "risk"]);
    const labels = approveLabels(t, c);
    assert.match(labels.label, /without preview.*risk limit/);
    assert.match(labels.confirm!, /before the preview finishes.*over the risk limit/);
  });
});

describe("the study's fall risk", () => {
  test("in words", () => {
    assert.equal(fallRiskText(0.1), "at most 10%");
    assert.equal(fallRiskText(0.025), "at most 2.5%");
    assert.equal(fallRiskText(0.07), "at most 7%");
    assert.equal(fallRiskText(1), "no limit (100%)");
    assert.equal(fallRiskText(0.001), "at most 0.1%");
  });
  test("typed as a percent", () => {
    assert.equal(parseFallRiskPercent("10"), 0.1);
    assert.equal(parseFallRiskPercent(" 100 "), 1);
    for (const bad of ["0", "-5", "101", "", "ten"]) assert.throws(() => parseFallRiskPercent(bad), /above 0 and at most 100/);
  });
});

describe("a trial's status label", () => {
  test("names a proposal the server withdrew, and leaves every other status as it is", () => {
    assert.equal(statusLabel({ status: "rejected", withdrawn: true }), "withdrawn");
    assert.equal(statusLabel({ status: "rejected", withdrawn: false }), "rejected");
    assert.equal(statusLabel({ status: "proposed" }), "proposed");
  });
});
