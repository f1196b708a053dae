"""The service's packages import downward only (issue 25): ``dogbo.core`` is the ground floor and imports no
domain; ``studies`` sits on ``trials`` (never both ways); the viewer sits on the domains it shows, and none of
them imports it. Every ``import`` counts, at the top of a module or inside a function."""

from __future__ import annotations

import ast
from pathlib import Path

import dogbo

PACKAGE = Path(dogbo.__file__).resolve().parent
DOMAINS = ("trials", "studies", "grids", "jobs", "proposers", "viewer", "auth", "audit", "robot")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path, source: str | None = None) -> set[str]:
    """Every module ``path`` (or ``source``, as that file) imports: a ``from m import n`` counts as ``m`` and
    ``m.n``; relative ones resolved."""
    name = module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text() if source is None else source, str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else [])) \
                if node.level else node.module or ""
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return found


def graph() -> dict[str, set[str]]:
    return {module_name(p): imported(p) for p in sorted(PACKAGE.rglob("*.py"))}


def package_of(module: str) -> str | None:
    """``trials`` for ``dogbo.trials.models`` (``models`` for the top-level ``dogbo.models``); None outside."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "dogbo" else None


def edges(imports: dict[str, set[str]], source: str, targets: tuple[str, ...]) -> list[str]:
    """``module -> imported`` for each module of package ``source`` that imports one of the ``targets``."""
    return sorted(f"{module} -> {target}" for module, found in imports.items() if package_of(module) == source
                  for target in found if package_of(target) in targets)


def test_core_imports_no_domain() -> None:
    assert edges(graph(), "core", DOMAINS) == []


def test_trials_and_studies_do_not_import_each_other() -> None:
    imports = graph()
    up, down = edges(imports, "trials", ("studies",)), edges(imports, "studies", ("trials",))
    assert not (up and down), "trials and studies import each other:\n" + "\n".join(up + down)
    assert not up, "studies sits on trials; trials imports it:\n" + "\n".join(up)


def test_no_domain_imports_the_viewer() -> None:
    imports = graph()
    assert [e for source in ("trials", "studies", "grids", "jobs") for e in edges(imports, source, ("viewer",))] == []


def test_jobs_imports_none_of_the_domains_whose_jobs_it_runs() -> None:
    """Grid chunks, previews and searches are job kinds registered with the dispatcher where the app is wired."""
    assert edges(graph(), "jobs", ("grids", "trials", "studies")) == []


def test_the_reader_sees_every_import() -> None:
    """Top-level and function-level imports, absolute and relative."""
    sample = PACKAGE / "trials" / "example.py"
    source = "from dogbo.studies.models import Study\ndef f():\n    import dogbo.viewer.routes\n    from . import x\n"
    imports = {module_name(sample): imported(sample, source)}
    assert edges(imports, "trials", ("studies",)) == ["dogbo.trials.example -> dogbo.studies.models",
                                                      "dogbo.trials.example -> dogbo.studies.models.Study"]
    assert edges(imports, "trials", ("viewer",)) == ["dogbo.trials.example -> dogbo.viewer.routes"]
    assert {"dogbo.trials", "dogbo.trials.x"} <= imports["dogbo.trials.example"]
