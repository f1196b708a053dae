// What the signed-in caller may do, as the server says (GET /me: permissions read, run, operate): the UI shows
// only the actions these allow, so a viewer sees no operator buttons. The server still checks every request.

export type Permission = "read" | "run" | "operate";

let granted: ReadonlySet<string> = new Set();

export function setPermissions(permissions: readonly string[]): void {
  granted = new Set(permissions);
}

export function may(permission: Permission): boolean {
  return granted.has(permission);
}
