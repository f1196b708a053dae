// What the signed-in caller may do, as the server says (GET /me: permissions read, run, operate): the UI shows
// only the actions these allow, so a viewer sees no operator buttons. The server still checks every request.

import type { TrialAction } from "./api-types";

export type Permission = "read" | "run" | "operate";

// The permission each trial action needs (the server's routes: the robot side runs, the rest operates).
const ACTION_NEEDS: Record<TrialAction, Permission> = {
  approve: "operate", reject: "operate", retry: "operate", start: "run", abort: "run", fail: "run", complete: "run",
};

let granted: ReadonlySet<string> = new Set();

export function setPermissions(permissions: readonly string[]): void {
  granted = new Set(permissions);
}

export function may(permission: Permission): boolean {
  return granted.has(permission);
}

/** Of the actions the server lists for a trial (its state machine's), those this caller may take. */
export function offeredActions(actions: readonly TrialAction[]): Set<TrialAction> {
  return new Set(actions.filter((a) => may(ACTION_NEEDS[a])));
}
