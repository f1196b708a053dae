// The REST API as the UI uses it: typed records and one fetch wrapper that turns errors into messages.

import type { AbortAction, GridOut, GridPoints, Meta, Operations, PoolState, SpaceInfo, StudyCreate, StudyOut,
  StudyStatus, TrialOut, TrialPage as TrialPageOut } from "./api-types";

// The records are the server's own schemas (api-types.ts, generated from the OpenAPI document), refined only
// where the server sends an untyped dict.
export type { GridStatus, PreviewStatus, StudyStatus, TrialAction, TrialStatus } from "./api-types";

export type Study = StudyOut;

export type Preview = NonNullable<TrialOut["preview"]>;

export type Trial = Omit<TrialOut, "proposal" | "has_replay"> & {
  proposal: Record<string, unknown> & { mean?: number; std?: number; phi_sim?: number; kernel?: string };
  has_replay: boolean;
};

export type TrialPage = Omit<TrialPageOut, "items"> & { items: Trial[] };

export type { GridPoints, Meta, PoolState, SpaceInfo, StudyCreate };
export type Grid = Omit<GridOut, "failures" | "pool"> & { failures: string[]; pool: PoolState | null };


export class ApiError extends Error {
  constructor(
    public status: number,
    message: string,
    public detail: Record<string, unknown> = {},
  ) {
    super(message);
  }
}

const TOKEN_KEY = "dogbo.token";

export function setToken(token: string | null): void {
  if (token) sessionStorage.setItem(TOKEN_KEY, token);
  else sessionStorage.removeItem(TOKEN_KEY);
}

export async function request<T>(method: string, path: string, body?: unknown): Promise<T> {
  const headers: Record<string, string> = {};
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (token) headers["Authorization"] = `Bearer ${token}`;
  let payload: BodyInit | undefined;
  if (body instanceof FormData) payload = body;
  else if (body !== undefined) {
    headers["Content-Type"] = "application/json";
    payload = JSON.stringify(body);
  }
  let res: Response;
  try {
    res = await fetch(`/api/v1${path}`, { method, headers, body: payload, credentials: "same-origin" });
  } catch {
    throw new ApiError(0, "the server cannot be reached; is `dogbo serve` running?");
  }
  const text = await res.text();
  const isJson = (res.headers.get("content-type") ?? "").includes("json");
  const data = !text ? null : isJson || !res.ok ? safeJson(text) : text;
  if (!res.ok) {
    const detail = (data && typeof data === "object" ? data : {}) as Record<string, unknown>;
    const message = typeof detail.error === "string" ? detail.error : `${res.status} ${res.statusText}`;
    throw new ApiError(res.status, message, detail);
  }
  return data as T;
}

type Op = keyof Operations;
type Body<K extends Op> = Operations[K]["body"];
type Query = Record<string, string | number | boolean | undefined>;

/** One operation of the API, typed by the generated `Operations`: `op` names it ("POST /studies/{study_id}/copy"),
 * `params` fills its path, `body` is its request body (type-checked), `query` its query string. */
export function call<K extends Op>(op: K, params: Record<string, number | string> = {},
  ...rest: [Body<K>] extends [never] ? [body?: undefined, query?: Query] : [body: Body<K>, query?: Query]): Promise<Operations[K]["response"]> {
  const [method, template] = op.split(" ");
  const [body, query] = rest;
  const path = template.replace(/\{(\w+)\}/g, (_, k: string) => {
    if (!(k in params)) throw new Error(`${op}: no value for {${k}}`);
    return encodeURIComponent(String(params[k]));
  });
  const q = new URLSearchParams(Object.entries(query ?? {}).flatMap(([k, v]) => (v === undefined ? [] : [[k, String(v)]])));
  return request<Operations[K]["response"]>(method, q.size ? `${path}?${q}` : path, body);
}

function safeJson(text: string): unknown {
  try {
    return JSON.parse(text);
  } catch {
    return { error: text.slice(0, 300) };
  }
}

export const api = {
  me: () => call("GET /me"),
  logout: () => call("POST /logout"),
  studies: (includeArchived = false) => call("GET /studies", {}, undefined, { include_archived: includeArchived || undefined }) as Promise<Study[]>,
  copyStudy: (id: number, name: string) => call("POST /studies/{study_id}/copy", { study_id: id }, { name }) as Promise<Study>,
  addManualTrial: (id: number, params: number[], notes: string) =>
    call("POST /studies/{study_id}/trials", { study_id: id }, { params, notes }) as Promise<Trial>,
  study: (id: number) => call("GET /studies/{study_id}", { study_id: id }) as Promise<Study>,
  createStudy: (spec: Body<"POST /studies">) => call("POST /studies", {}, spec) as Promise<Study>,
  setStudyStatus: (id: number, status: StudyStatus, version: number) =>
    call("POST /studies/{study_id}/status", { study_id: id }, { status, version }) as Promise<Study>,
  /** The predicted fall a proposal may carry (0 < fall_risk <= 1; 1: no limit). */
  setFallRisk: (id: number, fallRisk: number, version: number) =>
    call("POST /studies/{study_id}/fall-risk", { study_id: id }, { fall_risk: fallRisk, version }) as Promise<Study>,
  revision: (id: number) => call("GET /studies/{study_id}/revision", { study_id: id }),
  trials: (id: number, q: { status?: string; origin?: string; outcome?: string; notes?: string; order?: string; limit?: number;
                           offset?: number }) =>
    call("GET /studies/{study_id}/trials", { study_id: id }, undefined, {
      status: q.status || undefined, origin: q.origin || undefined, outcome: q.outcome || undefined, notes: q.notes || undefined,
      order: q.order ?? "number", limit: q.limit ?? 50, offset: q.offset ?? 0 }) as Promise<TrialPage>,
  allTrials: (id: number) => call("GET /studies/{study_id}/export", { study_id: id }, undefined, { format: "json" }) as Promise<Trial[]>,
  propose: (id: number, count = 1) => call("POST /studies/{study_id}/proposals", { study_id: id }, { count }) as Promise<Trial[]>,
  trial: (id: number) => call("GET /trials/{trial_id}", { trial_id: id }) as Promise<Trial>,
  preview: (id: number) => call("GET /trials/{trial_id}/preview", { trial_id: id }),
  approve: (t: Trial) => call("POST /trials/{trial_id}/approve", { trial_id: t.id }, { version: t.version }) as Promise<Trial>,
  reject: (t: Trial, reason: string) =>
    call("POST /trials/{trial_id}/reject", { trial_id: t.id }, { version: t.version, reason }) as Promise<Trial>,
  start: (t: Trial) => call("POST /trials/{trial_id}/start", { trial_id: t.id }, { version: t.version }) as Promise<Trial>,
  abort: (t: Trial, reason: string, outcome: AbortAction["outcome"], x_fall: number | null) =>
    call("POST /trials/{trial_id}/abort", { trial_id: t.id }, { version: t.version, reason, outcome, x_fall }) as Promise<Trial>,
  retry: (t: Trial) => call("POST /trials/{trial_id}/retry", { trial_id: t.id }, { version: t.version }) as Promise<Trial>,
  postResult: (t: Trial, body: Omit<Body<"POST /trials/{trial_id}/result">, "version">) =>
    call("POST /trials/{trial_id}/result", { trial_id: t.id }, { version: t.version, ...body }) as Promise<Trial>,
  postLog: (t: Trial, file: File) => {
    const form = new FormData();
    form.set("version", String(t.version));
    form.set("file", file);
    return call("POST /trials/{trial_id}/result/log", { trial_id: t.id }, form) as Promise<Trial>;
  },
  setExclusion: (t: Trial, excluded: boolean, reason: string) =>
    call("POST /trials/{trial_id}/exclusion", { trial_id: t.id }, { version: t.version, excluded, reason }) as Promise<Trial>,
  notes: (t: Trial, notes: string, notesVersion: number) =>
    call("PATCH /trials/{trial_id}/notes", { trial_id: t.id }, { notes, notes_version: notesVersion }) as Promise<Trial>,
  grid: (id: number) => call("GET /grids/{grid_id}", { grid_id: id }) as Promise<Grid>,
  grids: () => call("GET /grids") as Promise<Grid[]>,
  cancelGrid: (id: number) => call("POST /grids/{grid_id}/cancel", { grid_id: id }) as Promise<Grid>,
  gridPoints: (id: number, limit = 5000) => call("GET /grids/{grid_id}/points", { grid_id: id }, undefined, { limit }),
  /** The study's own jobs (its trials', its grid's), with the shared pool's workers and jobs in flight. */
  studyJobs: (id: number) => call("GET /studies/{study_id}/jobs", { study_id: id }),
  meta: () => call("GET /spaces"),
  gridEstimate: (q: { space: string; size: number; seconds: number; variants: number }) => call("GET /grids/estimate", {}, undefined, q),
  loginLink: (name: string, role: "operator" | "runner" | "viewer" = "operator") => call("POST /login-links", {}, { name, role }),
  report: (id: number) => call("GET /studies/{study_id}/report", { study_id: id }),
};
