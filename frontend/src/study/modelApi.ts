// GET /studies/{id}/model: what the study's model says (backend/dogbo/studies/diagnostics_schemas.py).

import { request } from "../api";

export interface ParameterImportance { parameter: string; index: number; first_order: number; lengthscale: number | null }

export interface ParameterSlice {
  parameter: string; index: number; edges: number[]; count: number[];
  mean: (number | null)[]; lower: (number | null)[]; upper: (number | null)[]; best: (number | null)[];
}

export interface ModelMap {
  x: string; y: string; x_index: number; y_index: number; x_edges: number[]; y_edges: number[];
  count: number[][]; mean: (number | null)[][]; best: (number | null)[][];
}

export interface TrialCheck {
  trial_id: number; number: number; status: string; params: number[]; cost: number; fell: boolean;
  loo_mean: number; loo_lower: number; loo_upper: number;
}

export interface StudyModel {
  study_id: number; kernel: string; scale: string; observations: number; fitted: boolean; fit_error: string | null;
  hypers: Record<string, unknown>; feature_names: string[]; parameters: string[];
  points: { candidates: number; used: number; subsampled: boolean };
  importance: ParameterImportance[]; interactions: number; slices: ParameterSlice[]; contour: ModelMap;
  trials: TrialCheck[]; loo: { rmse: number; spearman: number | null; trustworthy: boolean; verdict: string };
  cost_bounds: [number, number]; clamped: number;
}

export function fetchModel(studyId: number, x: string | null, y: string | null): Promise<StudyModel> {
  const p = new URLSearchParams();
  if (x) p.set("x", x);
  if (y) p.set("y", y);
  return request<StudyModel>("GET", `/studies/${studyId}/model${p.size ? `?${p}` : ""}`);
}
