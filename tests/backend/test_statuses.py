"""No status is a bare string in the service's code: every comparison, assignment and status argument names a
member of ``dogbo.statuses`` (a ``StrEnum``), so a typo is an error and a renamed status is found by the tools.
The check reads each module with ``ast``; only ``statuses.py`` itself spells the values."""

from __future__ import annotations

import ast
from pathlib import Path

from dogbo import statuses

PACKAGE = Path(statuses.__file__).resolve().parent
ALLOWED = {PACKAGE / "statuses.py"}
# Trial origins are no status: "neighbourhood" is also the key of a baseline's search record, "random" a kernel.
VALUES = frozenset(member.value for enum in vars(statuses).values()
                   if isinstance(enum, type) and issubclass(enum, statuses.StrEnum)
                   and enum not in (statuses.StrEnum, statuses.TrialOrigin)
                   for member in enum)


def _status(node: ast.AST | None) -> bool:
    return isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in VALUES


def _status_name(node: ast.AST | None) -> bool:
    """A target or key that holds a status: ``status``, ``x.status``, ``x.preview_status``, ``"status"``."""
    if isinstance(node, ast.Attribute):
        name = node.attr
    elif isinstance(node, ast.Name):
        name = node.id
    elif isinstance(node, ast.Constant) and isinstance(node.value, str):
        name = node.value
    else:
        return False
    return name == "status" or name.endswith("_status")


def _literals(node: ast.AST) -> list[ast.AST]:
    """The node, or the elements of a tuple, list or set literal."""
    return list(node.elts) if isinstance(node, ast.Tuple | ast.List | ast.Set) else [node]


def bare_statuses(source: str, filename: str = "<source>") -> list[str]:
    """``file:line: code`` for each status value spelt as a bare string where a status is compared or set."""
    tree = ast.parse(source, filename)
    found: list[ast.AST] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):  # x.status == "done", x.status in ("done", "failed")
            for operand in [node.left, *node.comparators]:
                found += [n for n in _literals(operand) if _status(n)]
        elif isinstance(node, ast.Assign | ast.AnnAssign):  # x.status = "failed"; x.status, x.error = "failed", e
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple):
                    pairs = zip(target.elts, node.value.elts, strict=False)
                else:
                    pairs = [(target, node.value)]
                found += [v for t, v in pairs if _status_name(t) and _status(v)]
            if isinstance(node.value, ast.Tuple | ast.List | ast.Set) and node.value.elts and len(node.value.elts) > 1 \
                    and all(_status(e) for e in node.value.elts):  # OPEN = ("pending", "running")
                found += node.value.elts
        elif isinstance(node, ast.keyword):  # status="running", .values(status="cancelled")
            if node.arg is not None and _status_name(ast.Name(node.arg)) and _status(node.value):
                found.append(node.value)
        elif isinstance(node, ast.Dict):  # {"status": "cancelled"}
            found += [v for k, v in zip(node.keys, node.values, strict=True) if _status_name(k) and _status(v)]
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get" \
                and node.args and _status(node.args[0]):  # counts.get("done", 0)
            found.append(node.args[0])
    lines = source.splitlines()
    return [f"{filename}:{line}: {lines[line - 1].strip()}" for line in sorted({n.lineno for n in found})]


def test_no_bare_status_in_the_service() -> None:
    bare = [hit for path in sorted(PACKAGE.rglob("*.py")) if path not in ALLOWED
            for hit in bare_statuses(path.read_text(), str(path.relative_to(PACKAGE.parent)))]
    assert not bare, "statuses spelt as bare strings (use the members of dogbo.statuses):\n" + "\n".join(bare)


def test_the_check_finds_them() -> None:
    sample = '''
if x.status == "done": pass
if x.status in ("done", "failed"): pass
if x.status not in ["pending"]: pass
if "running" != x.status: pass
x.status = "failed"
x.status, x.error = "failed", reason
api.trials(1, status="running")
q.values(status="cancelled")
record(after={"status": "cancelled"})
n = counts.get("done", 0)
OPEN = ("pending", "running")
'''
    assert [int(hit.split(":")[1]) for hit in bare_statuses(sample)] == list(range(2, 13))
    fine = '''
if x.status == Status.DONE: pass
if x.kind == "chunk": pass
message = "done"
help = Field(description="done")
body.get("error")
x.status = Status.FAILED
'''
    assert bare_statuses(fine) == []
