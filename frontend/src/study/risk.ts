// The risk the operator sees before approving: the proposal's predicted probability of walking (the server's
// `proposal.walk`) against the study's limit (`fall_risk`), and whether Approve needs a second, explicit click
// (the preview still simulating, or the proposal over the limit). The texts and the rules, apart from the DOM.

import type { Trial } from "../api";

/** What the proposer predicted about walking on this robot (`proposal.walk`; absent for manual, baseline and
 * older trials). */
export interface WalkPrediction {
  probability: number; // predicted P(walk), 0..1
  limit: number | null; // the least P(walk) the study accepts (1 - fall_risk); null: no limit
  over_limit: boolean; // no candidate met the limit: this is the safest one left, under the limit
  reason: string;
  // the robust DoG table at this point: its model variants that walked, or all its runs (nominal and variants)
  table: { walked: number; variants?: number; runs?: number } | null;
  nearby: { walked: number; fell: number } | null;
  preview: "walked" | "fell" | null; // the preview's run on the nominal model
  probability_before_preview: number | null;
  // the trial's own run in simulation: on the nominal model and, for a robust preview, the table's variants
  trial_runs: { walked: number; of: number } | null;
}

const num = (v: unknown): number | null => (typeof v === "number" && Number.isFinite(v) ? v : null);

/** The proposal's walk prediction, or null when it has none (or one this UI cannot read). */
export function walkPrediction(proposal: Record<string, unknown>): WalkPrediction | null {
  const w = proposal.walk;
  if (!w || typeof w !== "object") return null;
  const r = w as Record<string, unknown>;
  const probability = num(r.probability);
  if (probability === null) return null;
  const table = r.table && typeof r.table === "object" ? r.table as Record<string, unknown> : null;
  const nearby = r.nearby && typeof r.nearby === "object" ? r.nearby as Record<string, unknown> : null;
  return {
    probability,
    limit: num(r.limit),
    over_limit: r.over_limit === true,
    reason: typeof r.reason === "string" ? r.reason : "",
    table: tableCounts(table),
    nearby: nearby && num(nearby.walked) !== null && num(nearby.fell) !== null
      ? { walked: nearby.walked as number, fell: nearby.fell as number } : null,
    preview: r.preview === "walked" || r.preview === "fell" ? r.preview : null,
    probability_before_preview: num(r.probability_before_preview),
    trial_runs: runCounts(r.trial_runs),
  };
}

function runCounts(v: unknown): WalkPrediction["trial_runs"] {
  if (!v || typeof v !== "object") return null;
  const r = v as Record<string, unknown>;
  const walked = num(r.walked), of = num(r.of);
  return walked !== null && of !== null ? { walked, of } : null;
}

/** What the preview's runs said: "fell", or "walked on 4 of 9 runs" for a robust preview. */
function previewSaid(w: WalkPrediction): string | null {
  if (w.trial_runs && w.trial_runs.of > 1) return `walked on ${w.trial_runs.walked} of ${w.trial_runs.of} runs`;
  return w.preview;
}

function tableCounts(t: Record<string, unknown> | null): WalkPrediction["table"] {
  const walked = t ? num(t.walked) : null;
  if (!t || walked === null) return null;
  const variants = num(t.variants), runs = num(t.runs);
  if (variants !== null) return { walked, variants };
  return runs !== null ? { walked, runs } : null;
}

/** A probability as a whole percent, never rounded to a certainty it is not: "93%", "< 1%", "> 99%". */
export function percent(p: number): string {
  const whole = Math.round(100 * p);
  if (whole >= 100 && p < 1) return "> 99%";
  if (whole <= 0 && p > 0) return "< 1%";
  return `${whole}%`;
}

/** A limit as a percent, as exact as it was set: "90%", "99.9%". */
export function limitPercent(x: number): string {
  return `${Number((100 * x).toFixed(2))}%`;
}

/** A predicted fall over the allowed one, with enough decimals that it never reads as within it
 * ("10.2%" against 10%, "0.4%" against 0.1%). */
export function fallPercent(fall: number, allowed: number): string {
  const shownAllowed = Number((100 * allowed).toFixed(2));
  for (let d = 0; d < 3; d++) {
    if (Number((100 * fall).toFixed(d)) > shownAllowed) return d === 0 ? percent(fall) : `${Number((100 * fall).toFixed(d))}%`;
  }
  return `${Number((100 * fall).toFixed(3))}%`;
}

/** Whether the proposal is over the study's risk limit: no candidate met it, or its P(walk) is under it. */
export function overLimit(w: WalkPrediction): boolean {
  return w.over_limit || (w.limit !== null && w.probability < w.limit);
}

/** The proposal's predicted fall against the study's limit, for one over it: "predicted fall 39% > 10% allowed". */
function fallAgainstLimit(w: WalkPrediction): string {
  const fall = 1 - w.probability;
  if (w.limit === null) return `predicted fall ${percent(fall)}`;
  return `predicted fall ${fallPercent(fall, 1 - w.limit)} > ${limitPercent(1 - w.limit)} allowed`;
}

/** Whether it was proposed over the limit (no candidate met it), not only taken under it by its preview. */
function proposedOverLimit(w: WalkPrediction): boolean {
  if (!w.over_limit) return false;
  const before = w.probability_before_preview;
  return before === null || w.limit === null || before < w.limit;
}

/** The card's warning for a proposal over the limit, null for one within it. */
export function riskWarning(w: WalkPrediction): string | null {
  if (!overLimit(w)) return null;
  const text = `Over the study's risk limit: ${fallAgainstLimit(w)}`;
  if (proposedOverLimit(w)) return `${text}; no candidate left meets the limit (this is the safest one left).`;
  const before = w.probability_before_preview;
  if (w.preview !== null && before !== null && w.limit !== null && before >= w.limit && w.probability < before) {
    return `${text}: the simulated preview ${previewSaid(w)} (${percent(before)} before it).`;
  }
  return `${text}.`;
}

/** What the simulated preview did to the prediction, once it is known: "preview fell: 95% → 61%", or for a
 * robust preview "preview walked on 4 of 9 runs: 95% → 87%". */
export function previewEffect(w: WalkPrediction): string | null {
  const said = previewSaid(w);
  if (said === null) return null;
  if (w.probability_before_preview === null) return `preview ${said}`;
  return `preview ${said}: ${percent(w.probability_before_preview)} → ${percent(w.probability)}`;
}

/** Where the prediction comes from, for a tooltip: the table's model variants and the robot trials nearby. */
export function walkDetails(w: WalkPrediction): string {
  const parts = ["Predicted probability that this controller walks on the robot (not a fall)."];
  if (w.table?.variants !== undefined) parts.push(`Robust DoG table: ${w.table.walked} of ${w.table.variants} model variants walked here.`);
  else if (w.table?.runs !== undefined) parts.push(`DoG table: ${w.table.walked} of its ${w.table.runs} simulated runs walked here.`);
  if (w.trial_runs && w.trial_runs.of > 1) {
    parts.push(`Its preview (the trial's whole profile) walked on ${w.trial_runs.walked} of ${w.trial_runs.of} runs: the model and ${w.trial_runs.of - 1} variants.`);
  }
  if (w.nearby) parts.push(`This study's robot trials nearby (kernel-weighted): ${fmtCount(w.nearby.walked)} walked, ${fmtCount(w.nearby.fell)} fell.`);
  parts.push(w.limit === null ? "The study sets no limit." : `The study accepts at least ${limitPercent(w.limit)}.`);
  return parts.join(" ");
}

const fmtCount = (v: number) => String(Number(v.toFixed(1)));

/** One reason Approve asks for a second click. */
export interface Caution {
  kind: "preview" | "risk";
  line: string; // said beside the button
}

/** Why approving this trial needs a second, explicit click: its preview still simulating, its proposal over the
 * study's risk limit; none (one click) otherwise. */
export function approvalCautions(t: Trial): Caution[] {
  const out: Caution[] = [];
  if (t.preview_status === "pending") {
    out.push({ kind: "preview", line: "Preview still simulating: nothing is known yet of how this controller walks in simulation." });
  }
  const w = walkPrediction(t.proposal);
  if (w && overLimit(w)) out.push({ kind: "risk", line: `Over the study's risk limit: ${fallAgainstLimit(w)}.` });
  return out;
}

/** The Approve button's texts: at rest, and armed (after a first click, waiting for the second). */
export function approveLabels(t: Trial, cautions: Caution[]): { label: string; confirm: string | null } {
  const preview = cautions.some((c) => c.kind === "preview");
  const risk = cautions.some((c) => c.kind === "risk");
  if (!preview && !risk) return { label: t.preview_status === "failed" ? "Approve (preview failed)" : "Approve", confirm: null };
  const label = preview && risk ? "Approve without preview, over the risk limit"
    : preview ? "Approve without preview" : "Approve over the risk limit";
  const confirm = preview && risk ? "Click again to approve before the preview finishes and over the risk limit"
    : preview ? "Click again to approve before the preview finishes" : "Click again to approve over the risk limit";
  return { label, confirm };
}

/** How long an armed Approve waits for its second click before it reverts; a second click sooner than
 * ARM_MS after the first (a double-click) is not taken as the explicit one. */
export const CONFIRM_MS = 6000;
export const ARM_MS = 400;

/** A study's fall risk in words: "at most 10%", or "no limit" at 1. */
export function fallRiskText(fallRisk: number): string {
  return fallRisk >= 1 ? "no limit (100%)" : `at most ${limitPercent(fallRisk)}`;
}

/** A fall risk typed as a percent, as the fraction the API takes; throws what is wrong with it. */
export function parseFallRiskPercent(text: string): number {
  const v = Number(text.trim());
  if (!text.trim() || !Number.isFinite(v) || v <= 0 || v > 100) {
    throw new Error(`the fall risk must be a percent above 0 and at most 100 (100: no limit), not "${text}"`);
  }
  return v / 100;
}

/** A trial's status as the operator reads it: a proposal the server withdrew (its preview took it under the
 * study's limit) is "withdrawn", not "rejected" by someone. */
export function statusLabel(t: Pick<Trial, "status"> & { withdrawn?: boolean }): string {
  return t.withdrawn ? "withdrawn" : t.status;
}
