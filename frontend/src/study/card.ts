// The trial card: what is proposed (parameters against their bounds, prediction, preview, warnings), the
// lifecycle's actions for its state, the score form, and the notes editor.

import { may, offeredActions } from "../access";
import { type Study, type Trial, api } from "../api";
import { PHI_HELP, boundedCost, costHelp, fmtParam, gridWindowHelp, predictionHelp, previewSpan } from "../numbers";
import { act, ask, fmt, h, toast } from "../ui";
import { exclusionAction, exclusionWarnings } from "./exclusion";
import { speedPlot } from "./plots";
import { ARM_MS, CONFIRM_MS, type WalkPrediction, approvalCautions, approveLabels, limitPercent, percent, previewEffect, riskWarning,
  statusLabel, walkDetails, walkPrediction } from "./risk";

export interface CardContext {
  study: Study;
  spaceLower: number[];
  spaceUpper: number[];
  units: string[]; // each parameter's unit, "" for a pure number
  gridSeconds: number | null; // the grid window: seconds simulated per grid point
  allFell: number; // completed trials so far, if all of them fell (0 otherwise)
  onChanged: () => void;
  openViewer: (trial: Trial, source: "preview" | "robot") => void;
}

export function trialCard(trial: Trial | null, ctx: CardContext): HTMLElement {
  if (!trial) {
    return h("section", { class: "card", id: "trial-card" }, h("h2", {}, "Next proposal"),
      h("p", { class: "muted" }, may("operate") ? "Nothing proposed. Press Propose (the grid must be complete)."
        : "Nothing proposed yet."));
  }
  const p = trial.proposal;
  const pv = trial.preview;
  const card = h(
    "section",
    { class: "card", id: "trial-card", "data-trial": trial.id, "data-status": trial.status },
    h("div", { class: "row spread" },
      h("h2", {}, `Trial ${trial.number}`),
      h("span", { class: `badge ${trial.status}`, id: "trial-status", title: trial.withdrawn ? trial.reason ?? "" : "" },
        statusLabel(trial))),
    h("p", { class: "muted" }, `${trial.origin}${p.kernel ? ` · kernel ${p.kernel}` : ""}${trial.grid_index !== null ? ` · grid row ${trial.grid_index}` : ""}`),
    paramBars(trial, ctx),
    facts(trial, ctx),
  );
  const walk = walkPrediction(p);
  const risk = walk ? riskWarning(walk) : null;
  if (risk) card.append(h("div", { class: "risk-warning", id: "risk-warning", role: "alert" }, risk));
  const warnings = warningsFor(trial, ctx);
  if (warnings.length) card.append(h("ul", { class: "warnings", id: "warnings" }, ...warnings.map((w) => h("li", {}, w))));
  if (pv?.step_speeds?.length) card.append(speedChart(pv.step_speeds, pv.target_speeds ?? [], trial.step_speeds ?? []));
  const cautions = offeredActions(trial.actions).has("approve") ? approvalCautions(trial) : [];
  if (cautions.length) {
    // Approve asks for a second click: say why, each reason on its own line.
    card.append(h("div", { class: "approve-caution", id: "approve-caution" },
      h("strong", {}, "Approve needs a second click:"), h("ul", {}, ...cautions.map((c) => h("li", { "data-kind": c.kind }, c.line)))));
  }
  card.append(actions(trial, ctx));
  // "complete": a running trial's score, or a completed one's correction.
  if (offeredActions(trial.actions).has("complete")) {
    card.append(trial.status === "completed"
      ? h("details", { id: "correct" }, h("summary", {}, "Correct the result…"), scoreForm(trial, ctx, true))
      : scoreForm(trial, ctx, false));
  }
  card.append(may("operate") ? notesEditor(trial, ctx) : notesText(trial));
  return card;
}

/** The trial's numbers, each with what it means (a tooltip on its name, and a line where it puzzles). phi is
 * always the raw score (as in the CSV and JSON) and each names its window: the grid's or the whole trial. */
function facts(trial: Trial, ctx: CardContext): HTMLElement {
  const p = trial.proposal;
  const pv = trial.preview;
  const gridWin = ctx.gridSeconds === null ? "grid window" : `first ${ctx.gridSeconds} s`;
  const fact = (name: string, help: string, value: HTMLElement) => [h("dt", { title: help }, name), value];
  const predictionText = predictionHelp(ctx.study.cost_kind, p.model !== undefined);
  const bounded = p.mean !== undefined ? boundedCost(p.mean) : null;
  const predicted = bounded
    ? h("dd", { id: "predicted", title: predictionText }, `${fmt(bounded.value)} ± ${fmt(p.std)}${bounded.clamped ? " (clamped to what a cost can be)" : ""}`,
      h("p", { class: "explain", id: "predicted-explain" }, `the model's ${p.model !== undefined ? "median" : "mean"} ± 1 sd of the ${ctx.study.cost_kind} cost; lower is better`))
    : h("dd", { id: "predicted" }, "– (no model prediction: a baseline, manual, random or first trial)");
  const walk = walkPrediction(p);
  return h("dl", { class: "facts" },
    ...(walk ? fact("P(walk)", walkDetails(walk), walkFact(walk)) : []),
    ...fact("predicted cost", predictionText, predicted),
    ...fact(`phi_sim (grid, ${gridWin})`, `${PHI_HELP} ${gridWindowHelp(ctx.gridSeconds)}`,
      h("dd", { id: "phi-sim" }, fmt(p.phi_sim),
        h("p", { class: "explain" }, "Determinants-of-Gait score: 0 (falls at once) up to about 3 + speed per step; higher walks better"))),
    ...fact("preview", `The preview: this controller simulated for the whole trial (${ctx.study.seconds} s) on the nominal model. ${costHelp(ctx.study.cost_kind)}`,
      h("dd", { id: "preview-outcome" }, previewText(trial))),
    ...(pv?.phi !== undefined ? fact("preview_phi", PHI_HELP, h("dd", { id: "phi-preview" }, fmt(pv.phi),
      h("p", { class: "explain", id: "phi-preview-span" }, previewSpan(pv.duration, ctx.study.seconds)))) : []),
    ...(trial.cost !== null ? fact("result", costHelp(ctx.study.cost_kind), h("dd", { id: "result" }, resultText(trial))) : []),
    ...(trial.phi_hw !== null ? [
      ...fact(`phi_hw_comparable (robot, ${gridWin})`, `${PHI_HELP} ${gridWindowHelp(ctx.gridSeconds)}`, h("dd", { id: "phi-hw-comparable" }, fmt(trial.phi_hw_comparable))),
      ...fact("phi_hw (robot, whole trial)", PHI_HELP, h("dd", { id: "phi-hw" }, fmt(trial.phi_hw)))] : []),
    ...(trial.reason ? [h("dt", {}, "reason"), h("dd", {}, trial.reason)] : []),
  );
}

/** The proposal's predicted probability of walking on the robot, why, and what the preview did to it. */
function walkFact(w: WalkPrediction): HTMLElement {
  const effect = previewEffect(w);
  return h("dd", { id: "p-walk", title: walkDetails(w) },
    h("strong", { class: "p-walk", id: "p-walk-value" }, percent(w.probability)),
    h("span", { class: "muted" }, w.limit === null ? " · the study sets no limit" : ` · the study accepts at least ${limitPercent(w.limit)}`),
    w.reason ? h("p", { class: "explain", id: "p-walk-reason" }, w.reason) : null,
    effect ? h("p", { class: "explain", id: "p-walk-preview" }, effect) : null);
}

function previewText(t: Trial): string {
  if (t.preview_status === "pending") return "simulating…";
  if (t.preview_status === "failed") return `failed: ${t.preview?.error ?? "unknown"}`;
  const pv = t.preview;
  if (!pv) return "none";
  return pv.walked ? `walked ${fmt(pv.distance)} m in ${fmt(pv.duration, 1)} s (${pv.steps} steps), cost ${fmt(pv.cost)}`
    : `fell at ${fmt(pv.x_fall)} m after ${fmt(pv.duration, 1)} s`;
}

function resultText(t: Trial): string {
  const what = t.fell ? `fell at ${fmt(t.x_fall)} m` : `walked ${t.step_speeds?.length ?? 0} steps`;
  return `${what}; cost ${fmt(t.cost)} (${t.result_source})`;
}

function paramBars(trial: Trial, ctx: CardContext): HTMLElement {
  const rows = ctx.study.parameter_names.map((name, i) => {
    const lo = ctx.spaceLower[i], hi = ctx.spaceUpper[i];
    const pct = (v: number) => `${(100 * (v - lo)) / (hi - lo || 1)}%`;
    const v = trial.params[i];
    const safe = h("div", { class: "safe", style: `left:${pct(ctx.study.safe_lower[i])};width:calc(${pct(ctx.study.safe_upper[i])} - ${pct(ctx.study.safe_lower[i])})` });
    const unit = ctx.units[i] ?? "";
    const shown = fmtParam(v, lo, hi);
    const mark = h("div", { class: "mark", style: `left:${pct(v)}`, title: `${v}${unit ? ` ${unit}` : ""} (exact)` });
    const range = `${fmtParam(lo, lo, hi)} to ${fmtParam(hi, lo, hi, unit)}`;
    return h("div", { class: "param" },
      h("span", { class: "pname", title: unit ? `${name} in ${unit}` : name }, name),
      h("div", { class: "bar", role: "img", "aria-label": `${name} = ${shown}${unit ? ` ${unit}` : ""} in ${range}` }, safe, mark),
      h("span", { class: "num", title: `${v} (exact); bounds ${range}, safe box shaded` }, shown,
        unit ? h("span", { class: "unit" }, ` ${unit}`) : ""));
  });
  return h("div", { class: "params" }, ...rows);
}

function warningsFor(t: Trial, ctx: CardContext): string[] {
  const out: string[] = exclusionWarnings(t);
  if (t.preview?.fell) out.push(`The simulated preview fell at ${fmt(t.preview.x_fall)} m: expect a fall; keep the catch rope ready.`);
  if (t.preview_status === "failed") out.push("The preview simulation failed: nothing is known about this controller.");
  ctx.study.parameter_names.forEach((n, i) => {
    const lo = ctx.study.safe_lower[i], hi = ctx.study.safe_upper[i];
    const margin = 0.02 * (hi - lo);
    const shown = fmtParam(t.params[i], ctx.spaceLower[i], ctx.spaceUpper[i], ctx.units[i]);
    if (t.params[i] <= lo + margin || t.params[i] >= hi - margin) out.push(`${n} = ${shown} is at the edge of the safe box.`);
  });
  if (typeof t.proposal.std === "number" && t.proposal.std > 30) out.push(`The model is unsure here (± ${fmt(t.proposal.std)}).`);
  if (ctx.allFell >= 2 && t.status === "proposed") out.push(`All ${ctx.allFell} trials so far fell: hyperparameters stay at their defaults until something walks.`);
  if (t.origin === "manual") out.push("Manual trial: not proposed by the optimizer.");
  if (t.origin === "baseline") out.push("Baseline: a known controller, run before the optimizer proposes anything; its score is the optimizer's first observation.");
  const nb = t.proposal.neighbourhood as { status: string; simulations: number; centre_sim_cost?: number; best_sim_cost?: number | null } | undefined;
  const fellHere = t.fell === true && !t.excluded;  // its search lends no neighbours, and is not waited for
  const unused = " It fell on the robot, so its neighbours are not proposed: the study searches around its first walker instead.";
  if (nb?.status === "pending") out.push(fellHere ? `The simulator is still searching around it (${nb.simulations} runs).${unused}` : `The simulator is searching around it in simulation (${nb.simulations} runs); the next proposal waits for it.`);
  if (nb?.status === "done") {
    const gain = typeof nb.best_sim_cost === "number" ? ` best neighbour ${fmt(nb.best_sim_cost)} against its own ${fmt(nb.centre_sim_cost)} in simulation` : " no neighbour walked in simulation";
    out.push(`The simulator's search around it: ${nb.simulations} simulations,${gain}.${fellHere ? unused : ""}`);
  }
  if (nb?.status === "failed") out.push("The simulator's search around it failed; the optimizer goes on from the grid.");
  if (t.origin === "grid") {
    const why = typeof t.proposal.why === "string" ? ` (${t.proposal.why})` : "";
    out.push(`From the grid's ranking until a trial walks: the most robust walker in simulation within the study's fall risk${why}.`);
  }
  if (t.origin === "repeat") {
    const why = typeof t.proposal.why === "string" ? `: ${t.proposal.why}` : "";
    out.push(`A re-run of trial #${String(t.proposal.repeat_of)}${why}.`);
  }
  if (typeof t.proposal.reoffer_of === "number") {
    out.push(`Offered again in place of #${String(t.proposal.in_place_of)}: trial #${String(t.proposal.reoffer_of)}, withdrawn earlier in the same run of previews, is the likeliest of them to walk, and the study has no walker to run again.`);
  }
  if (t.origin === "neighbourhood") {
    const sim = typeof t.proposal.sim_cost === "number" ? ` It cost ${fmt(t.proposal.sim_cost)} in simulation; with the robot's offset so far the model expects ${fmt(t.proposal.mean)}.` : "";
    const stay = typeof t.proposal.why === "string" && t.proposal.why.includes("rather than a jump")
      ? " Proposed rather than a grid point: every grid candidate is less likely to walk on this robot." : "";
    out.push(`Neighbour of a known controller: the simulator's search around a baseline (or a cold study's first walker) found this change to it.${sim}${stay}`);
  }
  return out;
}

function speedChart(speeds: number[], targets: number[], robot: number[]): HTMLElement {
  return h("div", { class: "plot-area small", id: "speed-chart", "aria-label": "per-step speed of the preview against the target" },
    speedPlot(speeds, targets, robot));
}

function actions(t: Trial, ctx: CardContext): HTMLElement {
  const row = h("div", { class: "row actions" });
  const button = (label: string, id: string, run: (b: HTMLButtonElement) => Promise<unknown>, cls = "") => {
    const b = h("button", { type: "button", id, class: cls }, label);
    b.addEventListener("click", async () => {
      if (await act(b, () => run(b))) ctx.onChanged();
    });
    row.append(b);
  };
  // The actions the server lists for the trial's state, each only for a caller allowed it (GET /me).
  const offered = offeredActions(t.actions);
  if (offered.has("approve")) row.append(approveButton(t, ctx));
  if (offered.has("reject")) {
    button("Reject…", "reject", async () => {
      const v = await ask("Reject this proposal", [{ name: "reason", label: "Why (kept with the trial)", type: "textarea", required: true }]);
      if (v) await api.reject(t, v.reason);
    }, "secondary");
  }
  if (offered.has("start")) button("Start", "start", () => api.start(t));
  if (offered.has("abort")) {
    button("Abort…", "abort", async () => {
      const v = await ask("Abort this trial", [
        { name: "reason", label: "Reason", type: "textarea", required: true },
        { name: "outcome", label: "Score it as", options: ["fall", "abandoned"], value: "fall" },
        { name: "x_fall", label: "Distance before the fall (m, for a fall)", type: "number", value: "0" },
      ]);
      if (v) await api.abort(t, v.reason, v.outcome === "fall" ? "fall" : "abandoned", v.outcome === "fall" ? Number(v.x_fall) : null);
    }, "danger");
  }
  if (offered.has("retry")) button("Retry", "retry", () => api.retry(t));
  const exclusion = may("operate") ? exclusionAction(t) : null;
  if (exclusion) {
    button(exclusion.label, "exclusion", async () => {
      const v = await ask(exclusion.label.replace("…", ""), [{ name: "reason", label: "Why (kept with the trial and in the audit log)", type: "textarea", required: true }]);
      if (v) await api.setExclusion(t, exclusion.excluded, v.reason);
    }, "secondary");
    row.lastElementChild?.setAttribute("title", exclusion.title);
  }
  if (t.preview_status === "done") {
    const b = h("button", { type: "button", id: "open-3d", class: "secondary" }, "3-D: preview");
    b.addEventListener("click", () => ctx.openViewer(t, "preview"));
    row.append(b);
  }
  if (t.has_replay) {
    const b = h("button", { type: "button", id: "open-3d-robot", class: "secondary" }, "3-D: robot run");
    b.addEventListener("click", () => ctx.openViewer(t, "robot"));
    row.append(b);
  }
  return row;
}

/** Approve: one click, unless the trial has cautions (its preview still simulating, its proposal over the
 * study's risk limit); then the first click only arms it, saying so, and a second one within CONFIRM_MS
 * approves (not one of a double-click: ARM_MS). It reverts by itself; the card is drawn again (one click) once
 * the preview finishes. */
function approveButton(t: Trial, ctx: CardContext): HTMLButtonElement {
  const { label, confirm } = approveLabels(t, approvalCautions(t));
  const b = h("button", { type: "button", id: "approve", class: confirm ? "caution" : "", "aria-describedby": confirm ? "approve-caution" : null }, label);
  let armed: number | null = null;
  let armedAt = 0;
  const disarm = () => {
    if (armed !== null) window.clearTimeout(armed);
    armed = null;
    b.textContent = label;
    b.classList.remove("armed");
    delete b.dataset.armed;
  };
  b.addEventListener("click", async () => {
    if (confirm !== null && armed === null) {
      b.textContent = confirm;
      b.classList.add("armed");
      b.dataset.armed = "1";
      armed = window.setTimeout(disarm, CONFIRM_MS);
      armedAt = performance.now();
      return;
    }
    if (confirm !== null && performance.now() - armedAt < ARM_MS) return; // the rest of a double-click
    disarm();
    if (await act(b, () => api.approve(t))) ctx.onChanged();
  });
  return b;
}

/** The score form of a running trial, or (``correcting``) a completed trial's result to correct, filled with
 * the result it has: the new one replaces it, the old stays in the audit log. */
function scoreForm(t: Trial, ctx: CardContext, correcting: boolean): HTMLElement {
  const outcome = h("select", { name: "outcome", id: "score-outcome" }, h("option", { value: "walked" }, "walked"),
    h("option", { value: "fell", selected: correcting && t.fell === true }, "fell"));
  const xFall = h("input", { name: "x_fall", id: "score-x-fall", type: "number", step: "any", value: correcting && t.x_fall !== null ? String(t.x_fall) : "0" });
  const speeds = h("input", { name: "speeds", id: "score-speeds", placeholder: "0.41, 0.45, 0.52, …",
    value: correcting && t.step_speeds ? t.step_speeds.join(", ") : "" });
  const notes = h("input", { name: "notes", id: "score-notes" });
  const file = h("input", { type: "file", id: "score-log", accept: ".csv,text/csv" });
  const submit = h("button", { type: "submit", id: "score-submit" }, correcting ? "Save the correction" : "Save result");
  const form = h("form", { class: "stack score", id: "score-form" },
    h("h3", {}, correcting ? "Correct the result (the old one stays in the audit log)" : "Score the trial"),
    h("div", { class: "form-grid" },
      h("div", { class: "field" }, h("label", { for: outcome.id }, "Outcome"), outcome),
      h("div", { class: "field" }, h("label", { for: xFall.id }, "Distance before the fall (m)"), xFall),
      h("div", { class: "field wide" }, h("label", { for: speeds.id }, "Per-step speeds (m/s, comma-separated)"), speeds),
      h("div", { class: "field wide" }, h("label", { for: notes.id }, "Notes"), notes),
      h("div", { class: "field wide" }, h("label", { for: file.id }, "…or upload the robot log (CSV)"), file)),
    submit);
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const ok = await act(submit, async () => {
      if (file.files && file.files[0]) return api.postLog(t, file.files[0]);
      const fell = outcome.value === "fell";
      const list = speeds.value.split(/[,\s]+/).filter(Boolean).map(Number);
      if (list.some((v) => !Number.isFinite(v))) throw new Error("per-step speeds must be numbers separated by commas");
      return api.postResult(t, { fell, x_fall: fell ? Number(xFall.value) : null, step_speeds: list, notes: notes.value || null });
    }, correcting ? "Result corrected" : "Result saved");
    if (ok) ctx.onChanged();
  });
  return form;
}

/** The notes for a caller who may not edit them: shown, not editable. */
function notesText(t: Trial): HTMLElement {
  return h("div", { class: "stack notes" }, h("h3", {}, "Notes"),
    h("p", { id: "notes-text", class: t.notes ? "" : "muted" }, t.notes || "no notes"));
}

function notesEditor(t: Trial, ctx: CardContext): HTMLElement {
  const area = h("textarea", { id: "notes", rows: 3, "aria-label": "notes" });
  area.value = t.notes;
  const save = h("button", { type: "button", id: "save-notes", class: "secondary" }, "Save notes");
  const seenVersion = t.notes_version;
  save.addEventListener("click", async () => {
    const ok = await act(save, () => api.notes(t, area.value, seenVersion), "Notes saved");
    if (ok) ctx.onChanged();
    else toast("Your text is still in the box: copy it, reload the trial, and apply it again.", "error");
  });
  return h("div", { class: "stack notes" }, h("h3", {}, "Notes"), area, save);
}

