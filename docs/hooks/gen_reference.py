"""MkDocs hook: the API and CLI reference pages, generated at build time.

Nothing in these pages is written by hand, and no module name is written
here:

- **API reference**: one page per module found by walking ``src/lvsim``
  (``reference/api/<dotted.name>.md``), each a mkdocstrings ``:::`` block
  rendered from the docstrings; a package page shows the package docstring,
  what the package defines itself and links to the names it re-exports
  (documented on the page of the module that defines them); the overview
  page lists the public API (``lvsim.__all__``) with the first docstring
  line of each name.
- **CLI reference**: the click command tree of the typer app
  (``typer.main.get_command(lvsim.cli.app)``), every command with its usage,
  help text, arguments and options (``reference/cli.md``).

``on_config`` writes the reference entries into the nav (under the nav
entries named ``API reference`` and ``CLI reference``), ``on_files`` adds the
generated pages. Registered in ``mkdocs.yml`` under ``hooks:``.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PACKAGE = "lvsim"
API_DIR = "reference/api"
API_NAV = "API reference"
CLI_PAGE = "reference/cli.md"
CLI_NAV = "CLI reference"

# the documented source is this checkout's, also when another lvsim is installed
if str(SRC) not in sys.path:
    sys.path.insert(0, str(SRC))


def _sibling(name: str):
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# the docstring text as the API pages show it (Sphinx roles as code spans)
as_markdown = _sibling("griffe_docstrings").as_markdown


# ---------------------------------------------------------------- modules


def walk_modules(src: Path = SRC, package: str = PACKAGE) -> list[tuple[str, bool]]:
    """Every public module under ``src/<package>`` as ``(dotted name, is_package)``.

    A module or package whose name starts with ``_`` (``_version``,
    ``__main__``) is left out, and so is everything below it.
    """
    found = []
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        if any(part.startswith("_") for part in parts):
            continue
        # a folder without __init__.py is no package (data, templates)
        if not all(
            (src.joinpath(*parts[:i]) / "__init__.py").exists() for i in range(1, len(parts))
        ):
            continue
        found.append((".".join(parts), is_package))
    return sorted(found, key=lambda item: item[0].split("."))


def api_page(name: str) -> str:
    """The site path of a module's reference page."""
    return f"{API_DIR}/{name}.md"


def _first_line(obj) -> str:
    doc = as_markdown(inspect.getdoc(obj) or "")
    line = doc.strip().split("\n\n")[0].replace("\n", " ").strip()
    return line.replace("|", "\\|")


def _canonical(obj) -> str | None:
    """``module.qualname`` of where an object is defined, if it has one."""
    module = getattr(obj, "__module__", None)
    qualname = getattr(obj, "__qualname__", None)
    if not module or not qualname or not module.startswith(PACKAGE):
        return None
    return f"{module}.{qualname}"


def _exports(name: str) -> tuple[list[str], list[tuple[str, str, str, str]]]:
    """Of a package's ``__all__``: the names it defines, and the re-exported ones.

    Re-exports come as ``(name, canonical path, defining module, first
    docstring line)``.
    A package that cannot be imported here (an optional dependency missing)
    gives nothing: its page then renders with mkdocstrings' defaults.
    """
    try:
        module = importlib.import_module(name)
    except Exception:  # noqa: BLE001  (the page falls back to the static view)
        return [], []
    own, exported = [], []
    for public in getattr(module, "__all__", []):
        obj = getattr(module, public, None)
        target = _canonical(obj)
        if target is None or inspect.ismodule(obj):
            continue
        if target.rsplit(".", 1)[0] == name or target.startswith(f"{name}.{public}"):
            own.append(public)
        else:
            exported.append((public, target, obj.__module__, _first_line(obj)))
    return own, exported


def module_markdown(name: str, is_package: bool) -> str:
    """The reference page of one module: a mkdocstrings block, for a package
    its own members and a table of its re-exports."""
    if not is_package:
        return f"::: {name}\n"
    own, exported = _exports(name)
    if not own and not exported:
        return f"::: {name}\n"
    lines = [f"::: {name}", "    options:", f"      members: {own!r}", ""]
    if exported:
        lines += [
            "**Names exported here** (documented where they are defined):",
            "",
            "| name | defined in | summary |",
            "|---|---|---|",
        ]
        for public, target, module, summary in exported:
            lines.append(f"| [`{name}.{public}`][{target}] | [`{module}`][{module}] | {summary} |")
        lines.append("")
    return "\n".join(lines)


def overview_markdown(modules: list[tuple[str, bool]]) -> str:
    """The overview page: the public API of ``import lvsim`` and the module list."""
    lines = [
        "# API reference",
        "",
        "Generated from the docstrings at every build (`docs/hooks/gen_reference.py`",
        "walks `src/lvsim`). Examples in these pages use the public API below;",
        "the module pages document every public module.",
        "",
        "## `import lvsim`",
        "",
        "| name | summary |",
        "|---|---|",
    ]
    package = importlib.import_module(PACKAGE)
    for public in package.__all__:
        obj = getattr(package, public)
        target = _canonical(obj)
        if target is None:
            lines.append(f"| `{PACKAGE}.{public}` | `{obj!r}` |")
        else:
            lines.append(f"| [`{PACKAGE}.{public}`][{target}] | {_first_line(obj)} |")
    lines += ["", "## Modules", "", "| module | summary |", "|---|---|"]
    for name, _ in modules:
        try:
            summary = _first_line(importlib.import_module(name))
        except Exception:  # noqa: BLE001  (an optional dependency missing)
            summary = ""
        depth = name.count(".")
        indent = "&nbsp;&nbsp;" * max(depth - 1, 0)
        lines.append(f"| {indent}[`{name}`][{name}] | {summary} |")
    return "\n".join(lines) + "\n"


def api_nav(modules: list[tuple[str, bool]]) -> list:
    """Nav entries: the overview, then the modules nested by package."""
    tree: dict = {}
    for name, is_package in modules:
        node = tree
        for part in name.split(".")[1:]:
            node = node.setdefault(part, {})
        node[""] = (name, is_package)

    def entries(node: dict) -> list:
        out = []
        for key in sorted(k for k in node if k):
            child = node[key]
            name, is_package = child[""]
            if is_package:
                out.append({name: [{name: api_page(name)}, *entries(child)]})
            else:
                out.append({name: api_page(name)})
        return out

    own = tree.get("", (PACKAGE, True))[0]
    return [f"{API_DIR}/index.md", {own: api_page(own)}, *entries(tree)]


# ---------------------------------------------------------------- commands


def _md(text: str) -> str:
    """Help text as Markdown paragraphs (click's ``\\b`` no-rewrap marker dropped)."""
    paragraphs = [p.replace("\b\n", "").strip() for p in inspect.cleandoc(text).split("\n\n")]
    return "\n\n".join(_escape(p) for p in paragraphs if p)


def _escape(text: str) -> str:
    """Keep help text literal: no HTML tags, no reference links from ``[default: 1]``."""
    return text.replace("<", "&lt;").replace("[", "\\[").replace("]", "\\]")


def _cell(text: str) -> str:
    return _escape(" ".join(text.split())).replace("|", "\\|")


def cli_markdown() -> str:
    """The CLI reference: every command of the typer app, with usage, help,
    arguments and options, from the click command tree."""
    import typer

    from lvsim.cli import app

    group = typer.main.get_command(app)
    root = group.context_class(group, info_name=PACKAGE)
    lines = [
        "# CLI reference",
        "",
        "Generated at every build from the command tree of `lvsim`'s typer app",
        "(`docs/hooks/gen_reference.py`); the same text as `lvsim COMMAND --help`.",
        "",
        f"```text\n{group.get_usage(root)}\n```",
        "",
        _md(group.help or ""),
        "",
        "| command | summary |",
        "|---|---|",
    ]
    commands = group.list_commands(root)
    for name in commands:
        cmd = group.get_command(root, name)
        if not cmd.hidden:
            summary = _cell(inspect.cleandoc(cmd.help or "").split("\n\n")[0])
            lines.append(f"| [`lvsim {name}`](#lvsim-{name}) | {summary} |")
    lines.append("")
    for name in commands:
        cmd = group.get_command(root, name)
        if cmd.hidden:
            continue
        ctx = cmd.context_class(cmd, info_name=name, parent=root)
        lines += [f"## `lvsim {name}` {{#lvsim-{name}}}", ""]
        lines += [f"```text\n{cmd.get_usage(ctx)}\n```", "", _md(cmd.help or ""), ""]
        arguments = [p for p in cmd.params if p.param_type_name == "argument"]
        options = [p for p in cmd.params if p.param_type_name == "option" and not p.hidden]
        help_option = cmd.get_help_option(ctx)
        if help_option is not None:
            options.append(help_option)
        if arguments:
            lines += ["**Arguments**", "", "| argument | description |", "|---|---|"]
            for p in arguments:
                metavar = (p.metavar or p.name or "").upper() + ("..." if p.nargs == -1 else "")
                extra = " (required)" if p.required else ""
                helptext = _cell(getattr(p, "help", None) or "")
                lines.append(f"| `{metavar}` | {helptext}{extra} |")
            lines.append("")
        if options:
            lines += ["**Options**", "", "| option | description |", "|---|---|"]
            for p in options:
                record = p.get_help_record(ctx)
                if record is None:
                    continue
                decl, text = record
                lines.append(f"| `{' '.join(decl.split())}` | {_cell(text)} |")
            lines.append("")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- mkdocs events


def _replace_nav(nav: list, title: str, value) -> bool:
    for i, item in enumerate(nav):
        if isinstance(item, dict):
            for key, sub in item.items():
                if key == title:
                    nav[i] = {key: value}
                    return True
                if isinstance(sub, list) and _replace_nav(sub, title, value):
                    return True
    return False


def on_config(config, **kwargs):
    """Put the generated pages into the nav."""
    nav = config.get("nav")
    if nav is not None:
        _replace_nav(nav, API_NAV, api_nav(walk_modules()))
        _replace_nav(nav, CLI_NAV, CLI_PAGE)
    return config


def on_files(files, config, **kwargs):
    """Add the generated reference pages to the site's files."""
    from mkdocs.structure.files import File

    modules = walk_modules()
    pages = {f"{API_DIR}/index.md": overview_markdown(modules), CLI_PAGE: cli_markdown()}
    for name, is_package in modules:
        pages[api_page(name)] = module_markdown(name, is_package)
    for uri, content in pages.items():
        files.append(File.generated(config, uri, content=content))
    return files
