import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { OneAtATime, allFell, cardKey, currentTrial, mergeTrials, parseRevision, pendingPreviews, studyRoute, trialHash, whatChanged } from "../src/study/pageState";
import { fell, trial, walked } from "./trials";

describe("parseRevision", () => {
  test("its five parts", () => {
    assert.deepEqual(parseRevision("12.3.40.building.7"),
      { last: 12, previews: "3", chunks: "40", gridStatus: "building", version: "7" });
  });
  test("anything else is unknown", () => {
    assert.equal(parseRevision(""), null);
    assert.equal(parseRevision("12.3.40.building"), null);
    assert.equal(parseRevision("x.3.40.building.7"), null);
  });
});

describe("whatChanged: what a new revision fetches again", () => {
  const shown = parseRevision("12.3.40.building.7");
  const next = (revision: string) => whatChanged(shown, parseRevision(revision));
  test("everything on the first load, or when a revision does not parse", () => {
    const all = { study: true, grid: true, trials: "all", since: 0 };
    assert.deepEqual(whatChanged(null, shown), all);
    assert.deepEqual(whatChanged(shown, null), all);
  });
  test("nothing for the same revision", () => {
    assert.deepEqual(next("12.3.40.building.7"), { study: false, grid: false, trials: "none", since: 12 });
  });
  test("a chunk finished, or the grid's status moved: the grid only", () => {
    assert.deepEqual(next("12.3.41.building.7"), { study: false, grid: true, trials: "none", since: 12 });
    assert.deepEqual(next("12.3.40.complete.7"), { study: false, grid: true, trials: "none", since: 12 });
  });
  test("a new audit entry: the study and the trials changed since the one shown", () => {
    assert.deepEqual(next("15.3.40.building.7"), { study: true, grid: false, trials: "since", since: 12 });
  });
  test("a preview finished: the trials only", () => {
    assert.deepEqual(next("12.4.40.building.7"), { study: false, grid: false, trials: "since", since: 12 });
  });
  test("the study's version: the study only", () => {
    assert.deepEqual(next("12.3.40.building.8"), { study: true, grid: false, trials: "none", since: 12 });
  });
});

describe("the trials the page keeps", () => {
  test("changed trials replace theirs, new ones join, in number order", () => {
    const kept = [walked(1, 0.9), trial({ id: 2, status: "proposed" }), trial({ id: 3, status: "proposed" })];
    const merged = mergeTrials(kept, [trial({ id: 4, status: "proposed" }), trial({ id: 2, status: "approved", version: 2 })]);
    assert.deepEqual(merged.map((t) => [t.id, t.status]), [[1, "completed"], [2, "approved"], [3, "proposed"], [4, "proposed"]]);
  });
  test("the previews still running are asked for again", () => {
    const trials = [trial({ id: 1, preview_status: "done" }), trial({ id: 2, preview_status: "pending" }), trial({ id: 5, preview_status: "pending" })];
    assert.deepEqual(pendingPreviews(trials), [2, 5]);
  });
});

describe("currentTrial: the card's trial", () => {
  const trials = [walked(1, 0.9), trial({ id: 2, status: "proposed" }), trial({ id: 3, status: "approved" }),
    trial({ id: 4, status: "approved" }), trial({ id: 5, status: "rejected" })];
  test("the one selected", () => {
    assert.equal(currentTrial(trials, 5)?.id, 5);
  });
  test("else the oldest running, then approved, then proposed", () => {
    assert.equal(currentTrial(trials, null)?.id, 3);
    assert.equal(currentTrial([...trials, trial({ id: 6, status: "running" })], null)?.id, 6);
    assert.equal(currentTrial(trials.filter((t) => t.status !== "approved"), null)?.id, 2);
  });
  test("a selection no longer there falls back; no active trial, no card trial", () => {
    assert.equal(currentTrial(trials, 99)?.id, 3);
    assert.equal(currentTrial([walked(1, 0.9)], null), null);
  });
});

describe("cardKey: the card is drawn again when what it shows changes", () => {
  test("its trial's id, versions, preview and neighbourhood search", () => {
    const t = trial({ id: 7, version: 3, notes_version: 2, preview_status: "pending", proposal: { neighbourhood: { status: "pending" } } });
    assert.equal(cardKey(t), "7.3.2.pending.pending");
    assert.equal(cardKey(trial({ id: 7, version: 4, notes_version: 2 })), "7.4.2.done.");
    assert.equal(cardKey(null), "none");
  });
  test("and its walk prediction, which moves when the preview is folded in", () => {
    const before = trial({ id: 7, version: 3, notes_version: 2, proposal: { walk: { probability: 0.95, preview: null } } });
    const after = trial({ id: 7, version: 3, notes_version: 2, proposal: { walk: { probability: 0.61, preview: "fell" } } });
    assert.equal(cardKey(before), "7.3.2.done..0.95.");
    assert.notEqual(cardKey(before), cardKey(after));
  });
});

describe("allFell", () => {
  test("the completed trials' count while every one fell", () => {
    assert.equal(allFell([fell(1, 98), fell(2, 99.5), trial({ id: 3, status: "proposed" })]), 2);
    assert.equal(allFell([fell(1, 98), walked(2, 0.7)]), 0);
    assert.equal(allFell([trial({ id: 1, status: "proposed" })]), 0);
  });
});

describe("OneAtATime: refreshes never interleave", () => {
  test("calls made during a run make one more run, forced if any of them was", async () => {
    const runs: boolean[] = [];
    let release = () => {};
    const queue = new OneAtATime(async (force) => {
      runs.push(force);
      if (runs.length === 1) await new Promise<void>((resolve) => (release = resolve));
    }, () => false);
    const first = queue.run(false);
    assert.ok(queue.busy);
    void queue.run(false);
    void queue.run(true);
    void queue.run(false);
    release();
    await first;
    assert.deepEqual(runs, [false, true]);
    assert.ok(!queue.busy);
  });
  test("nothing runs once stopped", async () => {
    let runs = 0;
    const queue = new OneAtATime(async () => { runs += 1; }, () => true);
    await queue.run(true);
    assert.equal(runs, 0);
  });
});

describe("studyRoute: the study page's address", () => {
  test("a study, and a trial of it by number", () => {
    assert.deepEqual(studyRoute("#/studies/5"), { study: 5, trial: null });
    assert.deepEqual(studyRoute("#/studies/5/trials/12"), { study: 5, trial: 12 });
    assert.deepEqual(studyRoute(trialHash(5, 12)), { study: 5, trial: 12 });
    assert.equal(trialHash(5, null), "#/studies/5");
  });
  test("anything else is not a study page", () => {
    assert.equal(studyRoute("#/"), null);
    assert.equal(studyRoute("#/studies/x"), null);
  });
  test("a trial the address does not name in full leaves the study page without one", () => {
    assert.deepEqual(studyRoute("#/studies/5/trials/"), { study: 5, trial: null });
  });
});
