// Generated from the OpenAPI document by `python -m dogbo.openapi_ts`: do not edit.
// tests/backend/test_openapi_ts.py checks that it is current.

export interface AbortAction {
  /** the trial version you saw; a stale one gets 409 */
  version: number;
  reason: string;
  /** score it as a fall, or abandon it unscored */
  outcome: "fall" | "abandoned";
  /** distance walked before the fall, m (outcome fall) */
  x_fall?: number | null;
}

export interface AuditOut {
  id: number;
  at: string;
  actor: string;
  entity: string;
  entity_id: number;
  action: string;
  before: Record<string, unknown> | null;
  after: Record<string, unknown> | null;
}

export interface Body_check_log_mapping_api_v1_studies__study_id__log_mapping_check_post {
  /** a log of the robot (bag, .mat or CSV) */
  sample: string;
  /** a mapping to try (JSON); default: the study's */
  mapping?: string | null;
}

export interface Body_post_log_api_v1_trials__trial_id__result_log_post {
  /** the robot log: CSV, a ROS 2 bag (MCAP or SQLite3) or a MATLAB .mat file (v5 or v7.3) */
  file: string;
  version: number;
  /** override the fall detection */
  fell?: boolean | null;
  /** optional: replay frames of the run for the 3-D view, JSON {hz, columns, frames} with columns t, x, z, pitch, hip_0, knee_0, hip_1, knee_1 (base pose and joint angles) */
  replay?: string | null;
}

export interface Body_put_log_mapping_api_v1_studies__study_id__log_mapping_put {
  /** the mapping as JSON (GET's `mapping`); empty or null: the default */
  mapping: string;
  /** the study's version you saw */
  version: number;
  /** a log of the robot: saved only if the mapping reads it and the scorer takes it */
  sample?: string | null;
}

/** Where one column is, in a bag (``topic`` and ``field``) and/or a ``.mat`` file (``variable``). */
export interface Channel {
  /** a bag's topic, e.g. /atrias/odom */
  topic?: string | null;
  /** the message's field, e.g. pose.pose.position.x, data[0], position[left_knee]; a quaternion is read as its pitch */
  field?: string | null;
  /** a MATLAB variable, e.g. atrias.com_x */
  variable?: string | null;
  /** the variable's column, if it is a matrix */
  column?: number | null;
  /** s, ms, us, ns | m, cm, mm | rad, deg | 1 (a contact flag), N (a force) */
  unit: "s" | "ms" | "us" | "ns" | "m" | "cm" | "mm" | "rad" | "deg" | "1" | "N";
  /** -1 flips it (e.g. pitch logged with backward lean positive) */
  sign?: 1 | -1;
  /** a force contact: on the ground above this, N */
  threshold?: number | null;
}

export interface ColumnFound {
  column: string;
  /** the topic and field, or the variable, it was read from */
  source: string;
  samples: number;
  /** its least value in the scorer's unit (s, m, rad; a contact 0 or 1) */
  min: number;
  max: number;
}

export interface ColumnMissing {
  column: string;
  /** why it was not found, and what to fix */
  problem: string;
}

export interface Costs {
  hardware: number;
  simulation: number;
  speed_error: number;
  transport: number;
}

export interface DogScore {
  phi: number;
  m1: number;
  m2: number;
  m3: number;
  m4: number;
  steps_counted: number;
  time_fraction: number;
}

export interface DogThresholds {
  /** M1, m */
  swing_rise?: number;
  /** M2, m */
  com_height?: number;
  /** M3, rad */
  trunk_lean?: number;
}

/** Every error answer: what to fix, and for some the state it met (a 409 says the version it found). */
export interface ErrorOut {
  /** what went wrong and what to do about it */
  error: string;
  /** 422: each field that was refused, and why */
  problems?: string[] | null;
}

/** Exclude a scored trial from the model (and the best cost) without deleting it, or include it again. */
export interface ExclusionUpdate {
  /** the trial version you saw; a stale one gets 409 */
  version: number;
  reason: string;
  /** true: the optimizer no longer learns from it; false: it counts again (a flagged result counts from then on) */
  excluded: boolean;
}

export interface FallRiskChange {
  /** the predicted fall probability a proposal may carry (the walk model, proposers.walk_model): 0.1 offers only controllers at least 90% likely to walk on this robot, unless none is left, and then the card says so; 1: no limit */
  fall_risk: number;
  version: number;
}

/** Columns of a run; lengths must agree. ``contact`` may be omitted for logs with foot heights. */
export interface GaitLog {
  t: number[];
  com_x: number[];
  com_z: number[];
  pitch: number[];
  foot_z: [number[], number[]];
  contact?: [number[], number[]] | null;
}

export interface GaitRecord {
  steps: StepRecord[];
  fell: boolean;
  fall_time: number | null;
  x_fall: number | null;
  distance: number;
  duration: number;
  t_max: number;
  torque_sq_integral?: number;
  torque_abs_integral?: number;
  end_reason?: string;
}

export interface GridCreate {
  space: string;
  size: number;
  seed?: number;
  /** simulated seconds, at least 0.001 (one control tick) */
  seconds?: number;
  /** target speed of the grid runs (the paper: constant 0.5 m/s) */
  profile?: string;
  variant?: ModelVariant;
  /** a robust table: each point that walks on the model is also run on this many model variants (masses, inertia, SEA stiffness, torque limit, friction, sensor noise, control delay: dogbo_sim.variants.UNCERTAIN_RANGES); the share that walk is what the walk model starts from. 0: the model only (about a third of the build time) */
  variants?: number;
}

export interface GridEstimate {
  /** the build's expected wall time on this server's workers */
  seconds: number;
  /** what the estimate comes from */
  basis: string;
}

export interface GridOut {
  id: number;
  space: string;
  size: number;
  seed: number;
  seconds: number;
  profile: string;
  variant: Record<string, unknown>;
  variants?: number;
  chunk_size: number;
  status: GridStatus;
  created_at: string;
  completed_at: string | null;
  progress: GridProgress;
  failures?: string[];
  /** the simulation workers' state, while the grid builds */
  pool?: PoolState | null;
}

/** Grid values for plots: parameters and phi (and cost) of the requested rows. */
export interface GridPoints {
  indices: number[];
  params: number[][];
  phi: number[];
  cost: number[];
  fell: boolean[];
}

export interface GridProgress {
  chunks_total: number;
  chunks_done: number;
  chunks_failed: number;
  chunks_cancelled?: number;
  points_done: number;
  fraction: number;
  /** while building: the rate of the last chunks to finish (null until two have) */
  points_per_s?: number | null;
  /** while building: seconds left at that rate */
  eta_s?: number | null;
}

export const GridStatus = ["building", "complete", "failed", "cancelled"] as const;
export type GridStatus = (typeof GridStatus)[number];

export interface HardwareRobot {
  kind?: "hardware";
}

export interface Health {
  /** ok while the server answers */
  status: string;
  /** write requests queued for the writer now */
  writes_waiting: number;
  /** the write lock's hold times over the last 10,000 write transactions, ms: count, p50, p99, max; last: the number of this server's last write */
  write_lock_ms: Record<string, number>;
}

/** Offsets added to the nominal initial state (metres, radians, m/s). */
export interface InitialOffsets {
  hip_height?: number;
  pitch?: number;
  forward_speed?: number;
}

export interface JobResult {
  spec: JobSpec;
  record: GaitRecord;
  dog: DogScore;
  costs: Costs;
  trajectory?: Trajectory | null;
  log?: GaitLog | null;
}

export interface JobSpec {
  /** controller parameter space, e.g. raibert5d */
  space: string;
  params?: number[] | "default";
  /** speed profile, e.g. '0.4x15,1.0x15,0.2x15,0x5' or '0.5' */
  profile?: string;
  /** simulated seconds, at least 0.001 (one control tick) */
  seconds?: number;
  variant?: ModelVariant;
  thresholds?: DogThresholds;
  /** keep replay frames at this rate */
  trajectory_hz?: number | null;
  /** return the 1 kHz run log (the columns a robot log has) */
  keep_log?: boolean;
}

export interface JobsSummary {
  /** the study the counts are of; null: every study's */
  study_id?: number | null;
  /** jobs submitted to the pool and not finished, of every study (the pool is shared) */
  in_flight: number;
  /** grid chunks by status (a study's: its grid's) */
  grid_chunks: Record<string, number>;
  /** trial previews by status */
  previews?: Record<string, number>;
  /** searches around a known controller by status */
  neighbourhood_searches?: Record<string, number>;
  workers: WorkerOut[];
  pool: PoolState;
}

/** What a log mapping finds in a sample log. */
export interface LogCheck {
  /** csv | mcap | sqlite3 | mat5 | mat73, from the file's first bytes */
  format: string;
  /** every column found and the log passes the scorer's rules */
  ok: boolean;
  found?: ColumnFound[];
  missing?: ColumnMissing[];
  /** the file's topics (with their types) or variables */
  available?: string[];
  /** the scorer's samples (a bag: on its 1 kHz base) */
  samples?: number | null;
  seconds?: number | null;
  /** what the scorer refuses in it (the message an upload would get) */
  error?: string | null;
}

/** Each column's channel: ``t`` for ``.mat`` files (a bag's time is its stamps), the required columns, and the contacts (both or neither; without them touch-downs come from the foot heights). */
export interface LogMapping {
  t?: Channel | null;
  com_x: Channel;
  com_z: Channel;
  pitch: Channel;
  foot_z_left: Channel;
  foot_z_right: Channel;
  contact_left?: Channel | null;
  contact_right?: Channel | null;
}

export interface LogMappingOut {
  study_id: number;
  /** where each scored column is in the robot's bags and .mat files */
  mapping: LogMapping;
  /** the study has no mapping of its own: the layout 'dogbo sim --log' writes */
  default: boolean;
  /** the study's version (a change sends it back) */
  version: number;
  /** what the mapping found in the sample log sent with it */
  check?: LogCheck | null;
}

export interface LoginLink {
  /** who signs in with it, e.g. tablet at the robot */
  name: string;
  role?: "operator" | "runner" | "viewer";
}

export interface LoginLinkIssued {
  /** open it once in the browser to sign in: /login?token=... */
  path: string;
}

export interface LooSummary {
  /** root mean square of observed - loo_mean, cost units */
  rmse: number;
  /** rank correlation of loo_mean with the observed cost (3+ trials) */
  spearman: number | null;
  /** the model ranks the trials it has not seen as the robot did: at least 5 scored trials and a rank correlation of at least 0.5 */
  trustworthy: boolean;
  /** that, in one line for the operator */
  verdict: string;
}

export interface ManualTrialCreate {
  /** controller parameters in the study space's order */
  params: number[];
  notes?: string;
}

export interface Meta {
  spaces: Record<string, SpaceInfo>;
  /** named speed profiles and what each is */
  profiles: Record<string, string>;
  /** the kernels, the default first */
  kernels: string[];
  /** for kernel, acquisition, hyper_policy and cost_kind: each option and its line of help */
  choices: Record<string, Record<string, string>>;
  /** the option a new study takes of each choice */
  defaults: Record<string, string>;
}

/** The grid's candidates binned over two parameters: rows along y, columns along x. */
export interface ModelMap {
  x: string;
  y: string;
  x_index: number;
  y_index: number;
  x_edges: number[];
  y_edges: number[];
  /** candidates per cell, [y bin][x bin] */
  count: number[][];
  /** average predicted cost per cell; null: no grid point there */
  mean: ((number | null)[])[];
  /** lowest predicted cost per cell */
  best: ((number | null)[])[];
}

/** Scale factors and settings applied on top of the nominal ATRIAS parameters. */
export interface ModelVariant {
  torso_mass_scale?: number;
  leg_mass_scale?: number;
  boom_mass_scale?: number;
  torso_inertia_scale?: number;
  /** N m/rad */
  sea_stiffness?: number;
  /** N m at the motor output */
  torque_limit?: number;
  /** rad/s at the output */
  motor_speed_limit?: number;
  ground_friction?: number;
  /** rad or m, on measured joints */
  sensor_noise_std?: number;
  control_delay_ms?: number;
  noise_seed?: number;
  initial?: InitialOffsets;
}

export interface NotesUpdate {
  notes: string;
  /** the notes version you edited; a stale one gets 409 */
  notes_version: number;
}

export interface ParameterImportance {
  parameter: string;
  /** the parameter's position in the space */
  index: number;
  /** share of the variance of the predicted mean over the grid's candidates explained by this parameter alone (0..1) */
  first_order: number;
  /** the kernel's length scale of this parameter (normalized by the safe box) where the kernel has one: se and dog_cost; null for the DoG kernels, which compare simulated phi, not parameters */
  lengthscale?: number | null;
}

/** The grid's candidates binned by one parameter (equal bins over the safe box). */
export interface ParameterSlice {
  parameter: string;
  index: number;
  /** bin edges, bins + 1 values */
  edges: number[];
  /** candidates in each bin */
  count: number[];
  /** average predicted cost of the bin's candidates; null: empty bin */
  mean: (number | null)[];
  /** mean less their average posterior standard deviation */
  lower: (number | null)[];
  /** mean plus their average posterior standard deviation */
  upper: (number | null)[];
  /** lowest predicted cost in the bin */
  best: (number | null)[];
}

export interface PointsUsed {
  /** grid rows inside the safe box that no trial holds */
  candidates: number;
  /** rows the plots are computed from */
  used: number;
  /** true when over the limit: a seeded random subset (the study's seed) */
  subsampled: boolean;
}

/** The simulation workers as the dispatcher's watchdog last saw them. */
export interface PoolState {
  /** a LocalCluster in the server, or an external scheduler */
  kind: "local" | "scheduler";
  /** workers connected now */
  workers: number;
  /** false once there has been no worker for no_worker_timeout seconds */
  ok: boolean;
  /** how long there has been no worker; null while some are */
  no_workers_for_s?: number | null;
  /** times the watchdog restarted the local pool's workers */
  restarts?: number;
  /** what is wrong and what the server does about it */
  message?: string | null;
}

export const PreviewStatus = ["none", "pending", "done", "failed"] as const;
export type PreviewStatus = (typeof PreviewStatus)[number];

export interface ProposeRequest {
  /** batch size: proposals made together, each seeing the others */
  count?: number;
}

export interface ReasonAction {
  /** the trial version you saw; a stale one gets 409 */
  version: number;
  reason: string;
}

/** A hardware trial's outcome as the robot-side runner or the operator saw it. */
export interface ResultSummary {
  /** the trial version you saw; a stale one gets 409 */
  version: number;
  fell: boolean;
  /** distance before the fall, m */
  x_fall?: number | null;
  /** mean forward speed of each step, m/s */
  step_speeds?: number[];
  notes?: string | null;
}

export interface Revision {
  revision: string;
}

export interface SpaceInfo {
  names: string[];
  /** each parameter's unit; "" for a pure number */
  units: string[];
  /** what each parameter does */
  descriptions: string[];
  lower: number[];
  upper: number[];
  /** the hand-tuned controller */
  defaults: number[];
  controller: string;
  suggested: Suggested;
}

/** The stand-in robot: a simulator variant (e.g. the paper's perturbed masses) plays the robot. */
export interface StandInRobot {
  kind?: "stand-in";
  variant?: ModelVariant | null;
  /** use ModelVariant.perturbed(seed) instead */
  perturbed_seed?: number | null;
}

export interface StepRecord {
  index: number;
  start: number;
  end: number;
  stance_leg: number;
  com_z_start: number;
  com_z_end: number;
  pitch_start: number;
  pitch_end: number;
  swing_rise: number;
  speed: number;
  target_speed: number;
}

/** A new study with another study's settings: space, safe box, profile, length, cost, kernel and its settings, seed, grid (the same one, not rebuilt), robot, budget and known controllers; no trials. */
export interface StudyCopy {
  /** the new study's name (names are unique) */
  name: string;
}

export interface StudyCreate {
  name: string;
  space: string;
  /** defaults to the space's lower bounds */
  safe_lower?: number[] | null;
  /** defaults to the space's upper bounds */
  safe_upper?: number[] | null;
  /** speed profile of the hardware trials */
  profile?: string;
  /** time limit of a trial (at least one control tick) */
  seconds?: number;
  cost_kind?: "hardware" | "simulation";
  /** dog_cost | dog | dog_adjusted | dog_ard | se | random (GET /spaces "choices" says what each compares; the default, dog_cost: phi plus the grid's tracking and transport, and the parameters) */
  kernel?: string;
  acquisition?: "log_ei" | "ucb";
  hyper_policy?: "fixed" | "learned" | "gated";
  hyper_threshold?: number;
  /** random first trials; 0: with no known controller the first trial is the grid's best-phi point in the safe box */
  initial_random?: number;
  /** known controllers to run first, as trials #1, #2, ...: 'default' (the space's hand-tuned defaults) or a parameter vector; each is approved, run and scored like any trial, and the optimizer's first observations. No proposal is made while one is unscored. */
  baselines?: ("default" | number[])[];
  /** simulations of the search around each baseline (CMA-ES from it on the trial's own run, nominal model): the simulator's improvements on a known controller, proposed before the grid while the robot's scores say they pay; 0: none */
  neighbourhood?: number;
  seed?: number;
  /** an existing grid of the same space */
  grid_id?: number | null;
  /** or build a new grid for this study */
  grid?: GridCreate | null;
  robot?: HardwareRobot | StandInRobot;
  trial_budget?: number;
  /** the predicted fall probability a proposal may carry (the walk model, proposers.walk_model): 0.1 offers only controllers at least 90% likely to walk on this robot, unless none is left, and then the card says so; 1: no limit */
  fall_risk?: number;
}

export interface StudyModel {
  study_id: number;
  kernel: string;
  /** what the GP models: 'cost' or 'log(1 + cost)' (then bands are asymmetric) */
  scale: string;
  observations: number;
  /** hyperparameters fitted by marginal likelihood (else the defaults: hyper_policy gated before the costs span hyper_threshold, or fixed) */
  fitted: boolean;
  fit_error?: string | null;
  /** length scales (one per feature), outputscale, noise, constant mean */
  hypers: Record<string, unknown>;
  /** what each length scale is a length scale of */
  feature_names: string[];
  parameters: string[];
  points: PointsUsed;
  /** most important first */
  importance: ParameterImportance[];
  /** 1 - the sum of the first-order shares: the variance left to interactions between parameters (and binning noise) */
  interactions: number;
  /** one per parameter, in the space's order */
  slices: ParameterSlice[];
  contour: ModelMap;
  trials: TrialCheck[];
  loo: LooSummary;
  /** every predicted cost here is clamped to what a cost can be: 0 up to 100 (a fall at the start) */
  cost_bounds: [number, number];
  /** how many of the grid points' predicted means were outside cost_bounds (extrapolations far from the trials) */
  clamped: number;
}

export interface StudyOut {
  id: number;
  name: string;
  space: string;
  parameter_names: string[];
  safe_lower: number[];
  safe_upper: number[];
  profile: string;
  seconds: number;
  cost_kind: string;
  kernel: string;
  acquisition: string;
  hyper_policy: string;
  hyper_threshold: number;
  initial_random: number;
  neighbourhood: number;
  /** the predicted fall probability a proposal may carry (the walk model, proposers.walk_model): 0.1 offers only controllers at least 90% likely to walk on this robot, unless none is left, and then the card says so; 1: no limit */
  fall_risk: number;
  seed: number;
  grid_id: number | null;
  robot: HardwareRobot | StandInRobot;
  trial_budget: number;
  status: StudyStatus;
  created_at: string;
  version: number;
  trial_counts: Record<string, number>;
  best_cost: number | null;
}

/** active: proposes; paused, done: no proposals, no new trials; archived: as done, and left out of the default study list. Any of them can be set again. */
export const StudyStatus = ["active", "paused", "done", "archived"] as const;
export type StudyStatus = (typeof StudyStatus)[number];

export interface StudyStatusChange {
  /** active | paused | done | archived (hidden from the default list) */
  status: StudyStatus;
  version: number;
}

/** What a new study on the space starts from (the paper's set-up for it). */
export interface Suggested {
  profile: string;
  seconds: number;
  grid_seconds: number;
}

export interface TokenCreate {
  /** who or what holds it, e.g. robot-runner */
  name: string;
  role: "operator" | "runner" | "viewer";
}

export interface TokenInfo {
  id: number;
  name: string;
  role: string;
  /** api (until revoked), login (one-time sign-in link), session (a browser) */
  kind: string;
  created_at: string;
  expires_at: string | null;
  /** sessions only, to within a few minutes */
  last_used_at: string | null;
  revoked: boolean;
  /** usable now: not revoked, not expired, not idle too long */
  live: boolean;
}

export interface TokenIssued {
  name: string;
  role: string;
  /** shown once; only its hash is stored */
  token: string;
}

/** Downsampled replay frames: time, base (x, z, pitch) and the four leg joints. */
export interface Trajectory {
  hz: number;
  columns?: string[];
  frames: number[][];
  /** VNMC: when it took over from the start-up controller (s) */
  switch_time?: number | null;
}

/** The moves of the trial state machine; which ones a state allows is ``trials.lifecycle.ACTIONS``. */
export const TrialAction = ["approve", "reject", "start", "abort", "fail", "retry", "complete"] as const;
export type TrialAction = (typeof TrialAction)[number];

/** A scored trial: what it cost, and what the model predicts for it without it (leave-one-out). */
export interface TrialCheck {
  trial_id: number;
  number: number;
  status: string;
  params: number[];
  cost: number;
  fell: boolean;
  /** the cost predicted by the model fitted to the other trials */
  loo_mean: number;
  loo_lower: number;
  /** loo_mean -/+ one predictive standard deviation (noise included) */
  loo_upper: number;
}

/** Why a result that passed the physical rules looks unlike any simulated gait (``trials.plausibility``). */
export interface TrialFlag {
  /** which check: speed_tracking, identical_step_speeds, steady_com_height, steady_pitch, steady_com_speed or far_fall */
  rule: string;
  message: string;
}

/** What proposed a trial: the grid's ranking before the model (grid), the kernel's acquisition (bo), its random initial trials (random), the simulator's search around a known controller (neighbourhood), the study's best walker run again (repeat: ``proposers.repeat``); or the operator: a known controller first (baseline), one by hand (manual). */
export const TrialOrigin = ["baseline", "grid", "random", "bo", "manual", "neighbourhood", "repeat"] as const;
export type TrialOrigin = (typeof TrialOrigin)[number];

export interface TrialOut {
  id: number;
  study_id: number;
  number: number;
  params: number[];
  grid_index: number | null;
  origin: TrialOrigin;
  status: TrialStatus;
  proposal: Record<string, unknown>;
  preview_status: PreviewStatus;
  preview: {
  walked?: boolean | null;
  fell?: boolean | null;
  fall_time?: number | null;
  x_fall?: number | null;
  distance?: number | null;
  duration?: number | null;
  end_reason?: string | null;
  steps?: number | null;
  step_speeds?: number[] | null;
  target_speeds?: number[] | null;
  phi?: number | null;
  cost?: number | null;
  /** walked: of the runs on the model and its variants; of: how many */
  runs?: Record<string, number> | null;
  error?: string | null;
} | null;
  fell: boolean | null;
  x_fall: number | null;
  step_speeds: number[] | null;
  cost: number | null;
  /** the robot's DoG score over the whole trial (from its log) */
  phi_hw: number | null;
  /** the robot's DoG score on the grid's window (its first grid-seconds, scored as a run of that length): comparable with phi_sim */
  phi_hw_comparable?: number | null;
  /** an off-grid trial's (baseline, manual) own simulation on the grid's spec: what the optimizer sees of it */
  grid_row?: Record<string, unknown> | null;
  result_source: string | null;
  has_replay?: boolean;
  reason: string | null;
  abort_outcome: string | null;
  /** what about the result looks unlike any simulated gait; a flagged result is excluded until an operator includes it */
  flags?: TrialFlag[];
  /** rejected by the server before approval (the reason says why): its simulated preview took its P(walk) under the study's fall risk (proposal.walk), or another trial takes its place (the best walker run again, or a likelier proposal of the same run of withdrawals offered again); it does not count against the trial budget */
  withdrawn?: boolean;
  /** left out of the model (the optimizer's observations) and of the best cost, the trial kept */
  excluded?: boolean;
  /** why it is excluded, or why an operator included it */
  exclusion_reason?: string | null;
  /** the operator who last set the exclusion; null: the server (a flagged result held out) */
  exclusion_by?: string | null;
  notes: string;
  notes_version: number;
  operator: string | null;
  approved_by: string | null;
  created_at: string;
  approved_at: string | null;
  started_at: string | null;
  completed_at: string | null;
  version: number;
  /** the actions the trial state machine allows from this status (the UI shows these, within the caller's permissions: GET /me) */
  actions: TrialAction[];
}

export interface TrialPage {
  total: number;
  items: TrialOut[];
}

/** The states of the trial state machine (``trials.lifecycle``). */
export const TrialStatus = ["proposed", "approved", "rejected", "running", "completed", "aborted", "failed"] as const;
export type TrialStatus = (typeof TrialStatus)[number];

export interface Versioned {
  /** the trial version you saw; a stale one gets 409 */
  version: number;
}

export interface ViewerOut {
  /** the trial's 3-D view on this server (the study page embeds it); the same sign-in as the UI opens it */
  path: string;
  /** the same page as a whole address, as this request reached the server */
  url: string;
}

export interface WhoAmI {
  name: string;
  role: string;
  /** what this caller may do: read (everything a viewer sees), run (the robot side: start, abort, fail, post and correct results) and operate (everything else: approve, reject, propose, notes, studies, tokens); the UI shows only the actions these allow */
  permissions: string[];
}

export interface WorkerOut {
  address: string;
  name: string;
  threads: number | null;
  memory_limit: number | null;
  /** tasks the scheduler has given it now */
  tasks: number;
}

/** Each operation of the API under /api/v1: its request body and its answer. */
export interface Operations {
  "GET /health": { body: never; response: Health };
  "GET /spaces": { body: never; response: Meta };
  "POST /studies": { body: StudyCreate; response: StudyOut };
  "GET /studies": { body: never; response: StudyOut[] };
  "POST /studies/{study_id}/copy": { body: StudyCopy; response: StudyOut };
  "GET /studies/{study_id}": { body: never; response: StudyOut };
  "POST /studies/{study_id}/status": { body: StudyStatusChange; response: StudyOut };
  "POST /studies/{study_id}/fall-risk": { body: FallRiskChange; response: StudyOut };
  "GET /studies/{study_id}/log-mapping": { body: never; response: LogMappingOut };
  "PUT /studies/{study_id}/log-mapping": { body: FormData; response: LogMappingOut };
  "POST /studies/{study_id}/log-mapping/check": { body: FormData; response: LogCheck };
  "GET /studies/{study_id}/model": { body: never; response: StudyModel };
  "GET /studies/{study_id}/jobs": { body: never; response: JobsSummary };
  "GET /studies/{study_id}/report": { body: never; response: string };
  "GET /studies/{study_id}/revision": { body: never; response: Revision };
  "GET /studies/{study_id}/trials": { body: never; response: TrialPage };
  "POST /studies/{study_id}/trials": { body: ManualTrialCreate; response: TrialOut };
  "GET /studies/{study_id}/export": { body: never; response: unknown };
  "POST /trials/{trial_id}/viewer": { body: never; response: ViewerOut };
  "POST /studies/{study_id}/proposals": { body: ProposeRequest; response: TrialOut[] };
  "GET /trials/{trial_id}": { body: never; response: TrialOut };
  "GET /trials/{trial_id}/preview": { body: never; response: JobResult };
  "POST /trials/{trial_id}/approve": { body: Versioned; response: TrialOut };
  "POST /trials/{trial_id}/reject": { body: ReasonAction; response: TrialOut };
  "POST /trials/{trial_id}/start": { body: Versioned; response: TrialOut };
  "POST /trials/{trial_id}/abort": { body: AbortAction; response: TrialOut };
  "POST /trials/{trial_id}/fail": { body: ReasonAction; response: TrialOut };
  "POST /trials/{trial_id}/retry": { body: Versioned; response: TrialOut };
  "POST /trials/{trial_id}/result": { body: ResultSummary; response: TrialOut };
  "POST /trials/{trial_id}/result/log": { body: FormData; response: TrialOut };
  "PATCH /trials/{trial_id}/notes": { body: NotesUpdate; response: TrialOut };
  "POST /trials/{trial_id}/exclusion": { body: ExclusionUpdate; response: TrialOut };
  "GET /grids": { body: never; response: GridOut[] };
  "POST /grids": { body: GridCreate; response: GridOut };
  "GET /grids/estimate": { body: never; response: GridEstimate };
  "GET /grids/{grid_id}": { body: never; response: GridOut };
  "POST /grids/{grid_id}/retry": { body: never; response: GridOut };
  "POST /grids/{grid_id}/cancel": { body: never; response: GridOut };
  "GET /grids/{grid_id}/points": { body: never; response: GridPoints };
  "GET /jobs": { body: never; response: JobsSummary };
  "GET /audit": { body: never; response: AuditOut[] };
  "GET /tokens": { body: never; response: TokenInfo[] };
  "POST /tokens": { body: TokenCreate; response: TokenIssued };
  "DELETE /tokens/{token_id}": { body: never; response: TokenInfo };
  "POST /logout": { body: never; response: null };
  "POST /login-links": { body: LoginLink; response: LoginLinkIssued };
  "GET /me": { body: never; response: WhoAmI };
}
