// A result's flags (it passed the server's physical rules but looks unlike any simulated gait) and its exclusion
// from the model, as the trial card shows them; the rules live on the server (trials.plausibility).

import type { Trial } from "../api";
import { isScored } from "./plotData";

/** Whether the trial counts for the model and the best cost so far. */
export function counts(t: Trial): boolean {
  return isScored(t) && !t.excluded;
}

/** The card's warnings: one per flag, then why it is excluded (held out by the server, or an operator's choice). */
export function exclusionWarnings(t: Trial): string[] {
  const out = (t.flags ?? []).map((f) => `Flagged (${f.rule}): ${f.message}.`);
  if (t.excluded) {
    out.push(t.exclusion_by
      ? `Excluded from the model and the best cost by ${t.exclusion_by}: ${t.exclusion_reason ?? "no reason given"}.`
      : "Held out of the model and the best cost until an operator includes it: the result is flagged.");
  } else if (t.flags?.length && t.exclusion_by) {
    out.push(`Included in the model by ${t.exclusion_by}: ${t.exclusion_reason ?? "no reason given"}.`);
  }
  return out;
}

/** The card's button for an operator: exclude a scored trial, or include an excluded one; null for an unscored one. */
export function exclusionAction(t: Trial): { label: string; title: string; excluded: boolean } | null {
  if (!isScored(t)) return null;
  return t.excluded
    ? { label: "Include in the model…", excluded: false, title: t.flags?.length ? "Accept the flagged result: the optimizer learns from it and it may be the best cost" : "The optimizer learns from it again" }
    : { label: "Exclude from the model…", excluded: true, title: "The optimizer stops learning from it and it is no best cost; the trial and its result stay" };
}
