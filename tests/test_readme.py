"""The README's recording example runs word for word in an empty folder (nothing beside the
clone), and prints what the README shows."""

from __future__ import annotations

import contextlib
import io
import shlex
from pathlib import Path

import pytest

from dualkin.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _section(title: str) -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def _blocks(section: str, lang: str) -> list[str]:
    """The bodies of the fenced code blocks of language ``lang`` ("" for none), in order."""
    blocks, body, current = [], [], None
    for line in section.splitlines():
        if line.startswith("```"):
            if current is None:
                current, body = line[3:].strip(), []
            else:
                if current == lang:
                    blocks.append("\n".join(body))
                current = None
        elif current is not None:
            body.append(line)
    return blocks


def test_recording_example_runs_word_for_word(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("matplotlib", reason="the example draws a figure")
    section = _section("A helical axis from a recording")
    commands = [line for line in _blocks(section, "bash")[0].splitlines() if line.strip()]
    assert [c.split()[:2] for c in commands] == [["dualkin", "demo"], ["dualkin", "info"],
                                                ["dualkin", "axes"]]
    monkeypatch.chdir(tmp_path)  # an empty folder: no ../shared/data, no earlier outputs
    outputs = []
    for command in commands:
        argv = shlex.split(command)[1:]
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        assert code == 0, (command, err.getvalue())
        outputs.append(out.getvalue())
    for name in ("arm.c3d", "arm.trc", "arm.png", "dualkin-demo.png"):
        assert (tmp_path / name).is_file(), name
    # every line the README shows is printed (the README abridges, it does not invent)
    shown = [line for line in _blocks(section, "")[0].splitlines() if line.strip()]
    printed = outputs[-1].splitlines()
    for line in shown:
        assert line in printed, line


def test_readme_names_the_docs_build_command() -> None:
    section = _section("Documentation")
    assert "python -m sphinx -W --keep-going -b html docs docs/_build/html" in section
