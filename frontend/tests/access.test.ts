import assert from "node:assert/strict";
import { describe, test } from "node:test";
import { offeredActions, setPermissions } from "../src/access";

describe("offeredActions: the actions the server lists for a trial, within the caller's permissions", () => {
  test("an operator is offered every one", () => {
    setPermissions(["read", "run", "operate"]);
    assert.deepEqual([...offeredActions(["approve", "reject"])], ["approve", "reject"]);
    assert.deepEqual([...offeredActions(["abort", "fail", "complete"])], ["abort", "fail", "complete"]);
  });
  test("a runner, the robot side only", () => {
    setPermissions(["read", "run"]);
    assert.deepEqual([...offeredActions(["approve", "reject"])], []);
    assert.deepEqual([...offeredActions(["start", "abort"])], ["start", "abort"]);
    assert.deepEqual([...offeredActions(["retry"])], []);
  });
  test("a viewer, none", () => {
    setPermissions(["read"]);
    assert.deepEqual([...offeredActions(["start", "abort", "complete"])], []);
  });
  test("nothing the server does not list", () => {
    setPermissions(["read", "run", "operate"]);
    assert.deepEqual([...offeredActions([])], []);
  });
});
