// Trials for the tests: a completed one that walked or fell, or any other, with only the fields a test names.

import type { Trial } from "../src/api";

export function trial(fields: Partial<Trial> & { id: number }): Trial {
  return {
    number: fields.id, status: "completed", version: 1, notes_version: 1, preview_status: "done", fell: null, cost: null,
    params: [], proposal: {}, phi_hw: null, phi_hw_comparable: null, notes: "", ...fields,
  } as Trial;
}

export const walked = (id: number, cost: number, extra: Partial<Trial> = {}): Trial => trial({ id, fell: false, cost, ...extra });
export const fell = (id: number, cost: number, extra: Partial<Trial> = {}): Trial => trial({ id, fell: true, cost, ...extra });
