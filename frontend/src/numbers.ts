// The numbers the operator reads, explained where they are shown: parameters with units at a useful
// precision, phi, the grid window and the predicted cost. One home for these texts.

/** A parameter value: at least 3 significant digits, and enough decimals to tell apart values 0.2% of the
 * parameter's range apart (two neighbouring controllers), with its unit. */
export function fmtParam(v: number, lo: number, hi: number, unit = ""): string {
  const resolution = Math.abs(hi - lo) / 500 || Math.abs(v) / 1000 || 1e-3;
  const forRange = Math.max(0, -Math.floor(Math.log10(resolution)));
  const forValue = v === 0 ? 0 : Math.max(0, 2 - Math.floor(Math.log10(Math.abs(v))));
  const text = v.toFixed(Math.min(8, Math.max(forRange, forValue)));
  return unit ? `${text} ${unit}` : text;
}

export const PHI_HELP =
  "phi, the Determinants-of-Gait score (raw, as in the CSV and JSON): for each step, +1 if the swing foot rose over " +
  "0.1 m, +1 if the CoM height stayed within 2.5 cm, +1 if the trunk pitch stayed within 0.01 rad, plus the " +
  "step's mean forward speed (m/s); summed over the steps and multiplied by the fraction of the window survived. " +
  "0 for a controller that falls at once, up to about 3 + speed per step: higher walks more like a walk.";

export function gridWindowHelp(seconds: number | null): string {
  const s = seconds === null ? "a few" : String(seconds);
  return `The grid window: each grid point was simulated for ${s} s from standing on the nominal model. phi_sim, ` +
    `and the robot's phi on the grid window, score that window only, so they compare with each other.`;
}

export function costHelp(costKind: string): string {
  const walk = costKind === "simulation"
    ? "a walk costs its speed-tracking error (m/s: the norm over the steps of speed minus target) plus the cost of transport"
    : "a walk costs its speed-tracking error (m/s: the norm over the steps of speed minus target)";
  return `Cost: ${walk}; a fall costs 100 minus the distance walked (m). Lower is better.`;
}

export function predictionHelp(costKind: string, logModel: boolean): string {
  const what = logModel
    ? "the median the optimizer's model predicts for this trial's cost (it is fitted on log(1 + cost)), ± its spread to first order"
    : "the optimizer's model's posterior mean of this trial's cost ± one standard deviation";
  return `Predicted cost: ${what}, in the cost's units, shown within what a cost can be (${COST_BOUNDS[0]} to ` +
    `${COST_BOUNDS[1]}; a Gaussian process extrapolates beyond). ${costHelp(costKind)}`;
}

/** What a cost can be: 0 (the targets met exactly) up to 100 (a fall at the start: a fall costs 100 minus the distance). */
export const COST_BOUNDS: [number, number] = [0, 100];

/** A predicted cost within ``COST_BOUNDS``, and whether it had to be clamped. */
export function boundedCost(value: number): { value: number; clamped: boolean } {
  const v = Math.min(COST_BOUNDS[1], Math.max(COST_BOUNDS[0], value));
  return { value: v, clamped: v !== value };
}

/** The preview's run as its phi covers it: the whole trial, or the part it ran (it fell, or the profile ended). */
export function previewSpan(duration: number | null | undefined, seconds: number): string {
  if (duration === undefined || duration === null || duration >= seconds - 0.05) return `over the whole ${seconds} s trial`;
  return `over the ${duration.toFixed(1)} s it ran, of the ${seconds} s trial`;
}
