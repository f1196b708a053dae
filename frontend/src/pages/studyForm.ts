// The study form's rules apart from the DOM: bounds shown at the precision a person reads (and sent exact when
// left as shown), every problem of the form at its own field, the server's problems mapped to the fields they
// name, and a build time in words.

/** A bound as the form shows it: six significant digits ("-0.392699", not -0.39269908169872414). */
export function shownBound(v: number): string {
  return String(Number(v.toPrecision(6)));
}

/** The number a bound's field means: the exact bound when its text is still the shown one, else what was typed. */
export function boundValue(text: string, exact: number): number {
  return text.trim() === shownBound(exact) ? exact : Number(text);
}

export interface FormValues {
  name: string;
  seconds: string;
  budget: string;
  fallRisk: string;
  neighbourhood: string;
  initial: string;
  seed: string;
  newGrid: boolean;
  gridSize: string;
  gridSeconds: string;
  gridVariants: string;
  lower: number[]; // the safe box, as the fields mean them (boundValue)
  upper: number[];
  spaceLower: number[];
  spaceUpper: number[];
  names: string[];
  baselines: string; // "v1,v2,...; v1,v2,..."
}

export type Problems = Record<string, string>; // field name -> what to fix

function integer(text: string, lo: number, hi: number, what: string): string | null {
  const v = Number(text);
  if (!text.trim() || !Number.isInteger(v) || v < lo || v > hi) return `${what} must be a whole number from ${lo} to ${hi.toLocaleString("en")}`;
  return null;
}

function number(text: string, lo: number, hi: number, what: string, unit: string): string | null {
  const v = Number(text);
  if (!text.trim() || !Number.isFinite(v) || v < lo || v > hi) return `${what} must be from ${lo} to ${hi} ${unit}`;
  return null;
}

/** Every problem of the form, each at its field (the safe box's at `lo_i` / `hi_i`). */
export function formProblems(f: FormValues): Problems {
  const out: Problems = {};
  const put = (field: string, problem: string | null) => { if (problem) out[field] = problem; };
  if (!f.name.trim()) out.name = "give the study a name";
  put("seconds", number(f.seconds, 0.01, 120, "a trial's length", "s"));
  put("trial_budget", integer(f.budget, 1, 10_000, "the trial budget"));
  const risk = Number(f.fallRisk);
  if (!f.fallRisk.trim() || !Number.isFinite(risk) || risk <= 0 || risk > 100) out.fall_risk = "the fall risk must be a percent above 0 and at most 100 (100: no limit)";
  put("neighbourhood", integer(f.neighbourhood, 0, 1000, "the simulations around each known controller"));
  put("initial_random", integer(f.initial, 0, 100, "the random initial trials"));
  put("seed", integer(f.seed, 0, Number.MAX_SAFE_INTEGER, "the seed"));
  if (f.newGrid) {
    put("grid_size", integer(f.gridSize, 1, 1_000_000, "the grid's points"));
    put("grid_seconds", number(f.gridSeconds, 0.01, 60, "a grid run", "s"));
    put("grid_variants", integer(f.gridVariants, 0, 64, "the model variants"));
  }
  f.names.forEach((n, i) => {
    const lo = f.lower[i], hi = f.upper[i];
    if (!Number.isFinite(lo)) out[`lo_${i}`] = `${n}: the lower bound is not a number`;
    else if (lo < f.spaceLower[i]) out[`lo_${i}`] = `${n}: at least ${shownBound(f.spaceLower[i])} (the space's bound)`;
    if (!Number.isFinite(hi)) out[`hi_${i}`] = `${n}: the upper bound is not a number`;
    else if (hi > f.spaceUpper[i]) out[`hi_${i}`] = `${n}: at most ${shownBound(f.spaceUpper[i])} (the space's bound)`;
    if (Number.isFinite(lo) && Number.isFinite(hi) && lo >= hi && !out[`lo_${i}`]) out[`lo_${i}`] = `${n}: the lower bound must be under the upper`;
  });
  const vectors = f.baselines.split(";").map((v) => v.trim()).filter(Boolean);
  for (const [k, text] of vectors.entries()) {
    const values = text.split(",").map((v) => Number(v.trim()));
    if (values.length !== f.names.length || values.some((v) => !Number.isFinite(v))) {
      out.baselines = `known controller ${k + 1}: ${f.names.length} numbers separated by commas (${f.names.join(", ")})`;
      break;
    }
    const outside = values.findIndex((v, i) => v < f.lower[i] || v > f.upper[i]);
    if (outside >= 0) {
      out.baselines = `known controller ${k + 1}: ${f.names[outside]} = ${values[outside]} is outside the safe box`;
      break;
    }
  }
  return out;
}

// The form's field for each top-level name in the server's problems ("grid.size: ..." -> grid_size).
const SERVER_FIELDS: Record<string, string> = {
  name: "name", space: "space", profile: "profile", seconds: "seconds", cost_kind: "cost_kind", kernel: "kernel",
  acquisition: "acquisition", hyper_policy: "hyper_policy", initial_random: "initial_random", baselines: "baselines",
  neighbourhood: "neighbourhood", seed: "seed", trial_budget: "trial_budget", fall_risk: "fall_risk",
  "grid.size": "grid_size", "grid.seconds": "grid_seconds", "grid.variants": "grid_variants", grid_id: "grid_choice",
  "robot.perturbed_seed": "perturbed_seed",
};

/** The server's problems ("safe_lower.2: ...") at the fields they name; those that name none under "form". */
export function serverProblems(problems: string[]): Problems {
  const out: Problems = {};
  for (const p of problems) {
    const m = p.match(/^([\w.]+?)(?:\.(\d+))?: (.*)$/);
    let field = "form";
    if (m) {
      if ((m[1] === "safe_lower" || m[1] === "safe_upper") && m[2] !== undefined) field = `${m[1] === "safe_lower" ? "lo" : "hi"}_${m[2]}`;
      else field = SERVER_FIELDS[m[1]] ?? SERVER_FIELDS[`${m[1]}.${m[2] ?? ""}`] ?? "form";
    }
    out[field] = out[field] ? `${out[field]}; ${m ? m[3] : p}` : (field === "form" || !m ? p : m[3]);
  }
  return out;
}

/** A build time in words: "about 40 s", "about 26 min", "about 2.1 h". */
export function durationText(seconds: number): string {
  if (seconds < 90) return `about ${Math.max(1, Math.round(seconds))} s`;
  if (seconds < 5400) return `about ${Math.round(seconds / 60)} min`;
  return `about ${(seconds / 3600).toFixed(1)} h`;
}
