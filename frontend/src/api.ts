// The REST API as the UI uses it: typed records and one fetch wrapper that turns errors into messages.

import type { GridOut, GridPoints, JobsSummary, Meta, PoolState, SpaceInfo, StudyOut, TrialOut } from "./api-types";

// The records are the server's own schemas (api-types.ts, generated from the OpenAPI document), refined only
// where the server sends an untyped dict.
export type { GridStatus, PreviewStatus, StudyStatus, TrialAction, TrialStatus } from "./api-types";

export type Study = Omit<StudyOut, "robot" | "trial_counts" | "best_cost"> & {
  robot: { kind: string; variant?: Record<string, unknown> };
  trial_counts: Record<string, number>;
  best_cost: number | null;
};

export interface Preview {
  walked?: boolean;
  fell?: boolean;
  x_fall?: number | null;
  distance?: number;
  duration?: number;
  steps?: number;
  step_speeds?: number[];
  target_speeds?: number[];
  phi?: number;
  cost?: number;
  error?: string;
}

export type Trial = Omit<TrialOut, "proposal" | "preview" | "has_replay"> & {
  proposal: Record<string, unknown> & { mean?: number; std?: number; phi_sim?: number; kernel?: string };
  preview: Preview | null;
  has_replay: boolean;
};

export interface TrialPage {
  total: number;
  items: Trial[];
}

export type { GridPoints, Meta, PoolState, SpaceInfo };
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

function safeJson(text: string): unknown {
  try {
    return JSON.parse(text);
  } catch {
    return { error: text.slice(0, 300) };
  }
}

export const api = {
  me: () => request<{ name: string; role: string; permissions: string[] }>("GET", "/me"),
  logout: () => request<null>("POST", "/logout"),
  studies: (includeArchived = false) => request<Study[]>("GET", `/studies${includeArchived ? "?include_archived=true" : ""}`),
  copyStudy: (id: number, name: string) => request<Study>("POST", `/studies/${id}/copy`, { name }),
  addManualTrial: (id: number, params: number[], notes: string) =>
    request<Trial>("POST", `/studies/${id}/trials`, { params, notes }),
  study: (id: number) => request<Study>("GET", `/studies/${id}`),
  createStudy: (spec: unknown) => request<Study>("POST", "/studies", spec),
  setStudyStatus: (id: number, status: string, version: number) =>
    request<Study>("POST", `/studies/${id}/status`, { status, version }),
  /** The predicted fall a proposal may carry (0 < fall_risk <= 1; 1: no limit). */
  setFallRisk: (id: number, fallRisk: number, version: number) =>
    request<Study>("POST", `/studies/${id}/fall-risk`, { fall_risk: fallRisk, version }),
  revision: (id: number) => request<{ revision: string }>("GET", `/studies/${id}/revision`),
  trials: (id: number, q: { status?: string; origin?: string; outcome?: string; notes?: string; order?: string; limit?: number;
                           offset?: number }) => {
    const p = new URLSearchParams();
    for (const key of ["status", "origin", "outcome", "notes"] as const) if (q[key]) p.set(key, q[key]!);
    p.set("order", q.order ?? "number");
    p.set("limit", String(q.limit ?? 50));
    p.set("offset", String(q.offset ?? 0));
    return request<TrialPage>("GET", `/studies/${id}/trials?${p}`);
  },
  allTrials: (id: number) => request<Trial[]>("GET", `/studies/${id}/export?format=json`),
  propose: (id: number, count = 1) => request<Trial[]>("POST", `/studies/${id}/proposals`, { count }),
  trial: (id: number) => request<Trial>("GET", `/trials/${id}`),
  preview: (id: number) => request<Record<string, unknown>>("GET", `/trials/${id}/preview`),
  approve: (t: Trial) => request<Trial>("POST", `/trials/${t.id}/approve`, { version: t.version }),
  reject: (t: Trial, reason: string) => request<Trial>("POST", `/trials/${t.id}/reject`, { version: t.version, reason }),
  start: (t: Trial) => request<Trial>("POST", `/trials/${t.id}/start`, { version: t.version }),
  abort: (t: Trial, reason: string, outcome: string, x_fall: number | null) =>
    request<Trial>("POST", `/trials/${t.id}/abort`, { version: t.version, reason, outcome, x_fall }),
  retry: (t: Trial) => request<Trial>("POST", `/trials/${t.id}/retry`, { version: t.version }),
  postResult: (t: Trial, body: Record<string, unknown>) =>
    request<Trial>("POST", `/trials/${t.id}/result`, { version: t.version, ...body }),
  postLog: (t: Trial, file: File) => {
    const form = new FormData();
    form.set("version", String(t.version));
    form.set("file", file);
    return request<Trial>("POST", `/trials/${t.id}/result/log`, form);
  },
  setExclusion: (t: Trial, excluded: boolean, reason: string) =>
    request<Trial>("POST", `/trials/${t.id}/exclusion`, { version: t.version, excluded, reason }),
  notes: (t: Trial, notes: string, notesVersion: number) =>
    request<Trial>("PATCH", `/trials/${t.id}/notes`, { notes, notes_version: notesVersion }),
  grid: (id: number) => request<Grid>("GET", `/grids/${id}`),
  grids: () => request<Grid[]>("GET", "/grids"),
  cancelGrid: (id: number) => request<Grid>("POST", `/grids/${id}/cancel`),
  gridPoints: (id: number, limit = 5000) => request<GridPoints>("GET", `/grids/${id}/points?limit=${limit}`),
  /** The study's own jobs (its trials', its grid's), with the shared pool's workers and jobs in flight. */
  studyJobs: (id: number) => request<JobsSummary>("GET", `/studies/${id}/jobs`),
  meta: () => request<Meta>("GET", "/spaces"),
  gridEstimate: (q: { space: string; size: number; seconds: number; variants: number }) =>
    request<{ seconds: number; basis: string }>("GET", `/grids/estimate?${new URLSearchParams(
      Object.entries(q).map(([k, v]) => [k, String(v)]))}`),
  loginLink: (name: string, role: "operator" | "runner" | "viewer" = "operator") =>
    request<{ path: string }>("POST", "/login-links", { name, role }),
};
