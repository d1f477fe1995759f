"""The documentation as laws: every Python block of the README and docs/usage.md runs and prints
what the page says, the README's command-line call prints what it shows, every local link and
anchor resolves, and the API reference builds from the docstrings without a warning."""

import contextlib
import io
import logging
import os
import pathlib
import re
import shlex

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", ROOT / "docs" / "usage.md"]
FENCE = re.compile(r"```(\w*)\n(.*?)```", re.S)


def _blocks(path):
    """(language, text) of each fenced block, in order."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(path.read_text())]


def _same(printed, expected):
    lines = lambda text: [line.rstrip() for line in text.strip("\n").splitlines()]  # noqa: E731
    assert lines(printed) == lines(expected)


def _python_examples():
    for page in PAGES:
        blocks = _blocks(page)
        for k, (language, text) in enumerate(blocks):
            if language == "python":
                expected = blocks[k + 1][1] if k + 1 < len(blocks) and blocks[k + 1][0] == "text" else None
                yield pytest.param(text, expected, id=f"{page.name}-{k}")


@pytest.mark.parametrize("code, expected", list(_python_examples()))
def test_python_examples_run_and_print_what_the_page_shows(code, expected, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples may write files
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "<docs example>", "exec"), {"__name__": "__docs__"})
    assert expected is not None, "each example is followed by a ```text block of its output"
    _same(out.getvalue(), expected)


def test_readme_command_line_call_prints_what_it_shows(monkeypatch):
    from ellipgrasp.cli import main

    consoles = [text for language, text in _blocks(ROOT / "README.md") if language == "console"]
    assert consoles
    monkeypatch.chdir(ROOT)
    for text in consoles:
        command, *expected = text.strip("\n").splitlines()
        assert command.startswith("$ ellipgrasp ")
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main(shlex.split(command[len("$ ellipgrasp "):])) == 0
        _same(out.getvalue(), "\n".join(expected))


def _slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_local_links_and_anchors_resolve():
    pages = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]
    broken = []
    for page in pages:
        text = FENCE.sub("", page.read_text())
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+://", target):
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                broken.append(f"{page.name}: {target}")
            elif anchor and file.suffix == ".md":
                headings = re.findall(r"^#+ (.*)$", FENCE.sub("", file.read_text()), flags=re.M)
                if anchor not in {_slug(h) for h in headings}:
                    broken.append(f"{page.name}: {target} (no such heading)")
    assert not broken, broken


def test_api_reference_builds_without_warnings(tmp_path, caplog):
    """pdoc renders every module listed in docs/api_modules.txt (what `make docs` builds)."""
    import pdoc
    import pdoc.render

    modules = (ROOT / "docs" / "api_modules.txt").read_text().split()
    pdoc.render.configure(docformat="numpy")
    with caplog.at_level(logging.WARNING):
        pdoc.pdoc(*modules, output_directory=tmp_path)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING], caplog.text
    index = (tmp_path / "ellipgrasp.html").read_text()
    for name in ("evaluate", "Grasp", "Evaluation", "evaluate_ellipsoid"):
        assert name in index
    pages = {os.path.relpath(p, tmp_path) for p in tmp_path.rglob("*.html")}
    for module in modules:
        assert module.replace(".", "/") + ".html" in pages, module
