"""The documentation's examples run, and its references resolve.

Every ```python block of the pages in docs/ runs (one namespace per page,
in page order, in a temporary folder), and so does every command of a
```console block that starts with ``$ lvsim`` (in-process, through the typer
app). A block right after the comment ``<!-- docs-test: skip ... -->`` is
not run. Every dotted ``lvsim.x.y`` name the pages mention must import.
The generated CLI reference (docs/hooks/gen_reference.py) names every
command and option of the app.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
SKIP = re.compile(r"<!--\s*docs-test:\s*skip\b")
FENCE = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```\s*$", re.S | re.M)


def blocks(page: Path) -> list[tuple[str, str, int]]:
    """The runnable blocks of a page: (kind, code, line), kind python or console."""
    text = page.read_text(encoding="utf-8")
    found = []
    for match in FENCE.finditer(text):
        kind, code = match.group(1), match.group(2)
        if kind not in ("python", "console"):
            continue
        before = text[: match.start()].rstrip().rsplit("\n", 1)[-1]
        if SKIP.search(before):
            continue
        found.append((kind, code, text.count("\n", 0, match.start()) + 1))
    return found


def console_commands(code: str) -> list[str]:
    """The ``$ lvsim ...`` commands of a console block (``\\`` continues a line)."""
    commands, current = [], None
    for line in code.splitlines():
        if current is not None:
            current += " " + line.strip()
        elif line.startswith("$ lvsim"):
            current = line[2:].strip()
        else:
            continue  # output shown in the block
        if current.endswith("\\"):
            current = current[:-1]
        else:
            commands.append(current)
            current = None
    return commands


RUNNABLE = [page for page in PAGES if blocks(page)]


@pytest.mark.parametrize("page", RUNNABLE, ids=[p.name for p in RUNNABLE])
def test_page_examples_run(page, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from typer.testing import CliRunner

    from lvsim.cli import app

    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    namespace: dict = {"__name__": f"docs_{page.stem.replace('-', '_')}"}
    for kind, code, line in blocks(page):
        where = f"{page.name}:{line}"
        if kind == "python":
            exec(compile(code, where, "exec"), namespace)  # noqa: S102
            continue
        for command in console_commands(code):
            args = shlex.split(command)[1:]
            result = runner.invoke(app, args)
            assert result.exit_code == 0, (
                f"{where}: `{command}` exited {result.exit_code}\n" + (result.output[-3000:])
            )
    import matplotlib.pyplot as plt

    plt.close("all")


def test_every_task_page_has_an_example():
    tasks = ["getting-started", "lateral-test", "paper", "sweeps", "measured"]
    tasks += ["curve-twist", "advice"]
    assert {p.stem for p in RUNNABLE} >= set(tasks)


NAME = re.compile(r"(?<![\w./-])lvsim(?:\.[A-Za-z_]\w*)+")
FROM = re.compile(r"from[ \t]+(lvsim(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#]+)")


def resolves(dotted: str) -> bool:
    """Whether a dotted name is a module, or an attribute of the longest module prefix."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        module = ".".join(parts[:i])
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:
            found = False
        if not found:
            continue
        obj = importlib.import_module(module)
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_named_code_exists():
    """A page naming ``lvsim.a.b`` (or ``from lvsim.a import b``) names real code."""
    missing = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        names = {m.group(0).rstrip(".") for m in NAME.finditer(text)}
        for module, imported in FROM.findall(text):
            imported = imported.strip("() \n")
            for name in (n.split(" as ")[0].strip() for n in imported.split(",")):
                if name:
                    names.add(f"{module}.{name}")
        # file names, not code: report.html.j2, lvsim.toml
        names = {n for n in names if not re.search(r"\.(toml|html|j2|json|md|py|fmu)$", n)}
        missing += [f"{page.name}: {n}" for n in sorted(names) if not resolves(n)]
    assert not missing, "names in the docs that do not import:\n" + "\n".join(missing)


def _hook():
    spec = importlib.util.spec_from_file_location(
        "gen_reference", DOCS / "hooks" / "gen_reference.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cli_reference_is_the_command_tree():
    import typer

    from lvsim.cli import app

    text = _hook().cli_markdown()
    group = typer.main.get_command(app)
    for name, command in group.commands.items():
        assert f"## `lvsim {name}`" in text
        for param in command.params:
            if param.param_type_name == "option" and not param.hidden:
                assert param.opts[0] in text, (name, param.opts)


def test_api_reference_walks_the_package():
    hook = _hook()
    modules = dict(hook.walk_modules())
    on_disk = {
        ".".join(p.relative_to(ROOT / "src").with_suffix("").parts)
        for p in (ROOT / "src" / "lvsim").rglob("*.py")
        if not any(part.startswith("_") for part in p.relative_to(ROOT / "src").parts)
    }
    assert on_disk <= set(modules)
    assert modules["lvsim"] is True
    for name, is_package in modules.items():
        page = hook.module_markdown(name, is_package)
        assert page.startswith(f"::: {name}\n")
