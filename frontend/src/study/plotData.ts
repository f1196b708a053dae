// The study plots' data, apart from drawing them (plots.ts, compare.ts): the scored trials, best cost so far,
// phi against cost, and phi simulated against phi on the robot, with walked and fell trials apart.

import type { GridPoints, Trial, TrialStatus } from "../api";

/** The statuses of a scored trial: completed, or aborted and scored (a fall), as the server's `lifecycle.SCORED`
 * (the best cost, the model's observations) counts them. */
export const SCORED: readonly TrialStatus[] = ["completed", "aborted"];

/** Whether the trial has a score that counts as the server counts it (excluded or not). */
export function isScored(t: Trial): boolean {
  return SCORED.includes(t.status) && t.cost !== null;
}

/** The scored trials, in trial-number order. */
export function scoredTrials(trials: Trial[]): Trial[] {
  return trials.filter(isScored).sort((a, b) => a.number - b.number);
}

/** The trials that walked and those that fell, for a series each (a fall is drawn as a triangle). */
export function outcomes(trials: Trial[]): [string, Trial[], boolean][] {
  return [["walked", trials.filter((t) => !t.fell), false], ["fell", trials.filter((t) => t.fell), true]];
}

/** [trial number, lowest cost up to it] for each scored trial that counts: an excluded one (an operator's choice, or
 * a flagged result held out) is never the best. */
export function bestSoFar(scored: Trial[]): [number, number][] {
  let best = Infinity;
  return scored.filter((t) => !t.excluded).map((t) => [t.number, (best = Math.min(best, t.cost!))]);
}

/** What the best-cost plot shows, in words (for tests and screen readers). */
export function bestCostLabel(scored: Trial[]): string {
  const counted = scored.filter((t) => !t.excluded);
  const left = scored.length - counted.length;
  return `best cost ${counted.length ? Math.min(...counted.map((t) => t.cost!)).toFixed(2) : "none"} after ${scored.length} trials${left ? ` (${left} excluded)` : ""}`;
}

/** The grid's points as [phi, cost], those that fell and those that walked. */
export function gridPhiCost(grid: GridPoints): { fell: [number, number][]; walked: [number, number][] } {
  const pick = (fell: boolean) => grid.phi.flatMap((p, i): [number, number][] => (Boolean(grid.fell[i]) === fell ? [[p, grid.cost[i]]] : []));
  return { fell: pick(true), walked: pick(false) };
}

/** [phi_sim, cost, trial number] of the trials whose proposal knew phi_sim. */
export function trialPhiCost(trials: Trial[]): [number, number, number][] {
  return trials.map((t) => [t.proposal.phi_sim ?? null, t.cost, t.number] as [number | null, number, number])
    .filter((d): d is [number, number, number] => d[0] !== null);
}

/** How many parameter axes the parallel coordinates show unless the operator picks: every one up to this, else
 * the ones the trials spread over most (a 50-D study's lines are unreadable over 50 axes). */
export const PARALLEL_AXES = 9;

/** The default axes: all parameters when they are few, else the PARALLEL_AXES whose scored values spread the
 * widest across the safe box (standard deviation over the box's width), in the space's order. */
export function defaultParallelAxes(scored: Trial[], lower: number[], upper: number[]): number[] {
  const all = lower.map((_, i) => i);
  if (lower.length <= PARALLEL_AXES) return all;
  const spread = all.map((i) => {
    const v = scored.map((t) => (t.params[i] - lower[i]) / ((upper[i] - lower[i]) || 1));
    const mean = v.reduce((a, b) => a + b, 0) / (v.length || 1);
    return v.reduce((a, b) => a + (b - mean) ** 2, 0) / (v.length || 1);
  });
  return [...all].sort((a, b) => spread[b] - spread[a] || a - b).slice(0, PARALLEL_AXES).sort((a, b) => a - b);
}

/** phi simulated against phi on the robot: the scored trials that have both, and the square both axes share
 * (whole numbers around [0, 1] and every value). */
export function mismatch(scored: Trial[]): { trials: Trial[]; lo: number; hi: number } {
  const trials = scored.filter((t) => t.phi_hw_comparable !== null && t.proposal.phi_sim !== undefined);
  const all = trials.flatMap((t) => [t.proposal.phi_sim as number, t.phi_hw_comparable!]);
  return { trials, lo: Math.floor(Math.min(...all, 0)), hi: Math.ceil(Math.max(...all, 1)) };
}

