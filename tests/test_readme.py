"""Every command of every README code block runs word for word, in order, in an empty folder
(nothing beside the clone: no earlier outputs, no data of the developers), and the recording
example prints what the README shows.  The README's Python blocks are doctests
(``--doctest-glob='README.md'``)."""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from dualkin.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"

#: Setup steps of the quick start that the suite does not repeat (they install the package the
#: suite is already running); any other command that is not ``dualkin`` fails the test.
SETUP = (
    "python3 -m venv .venv",
    ".venv/bin/pip install -q -e \".[all]\"",
    ".venv/bin/pip install -q -e \".[test]\"",
    ".venv/bin/python -m pytest -q",
)


def _text() -> str:
    return README.read_text(encoding="utf-8")


def _section(title: str) -> str:
    text = _text()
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


def _commands() -> list[str]:
    """Every command of the README's shell blocks, in order (``a && b`` is two commands)."""
    out = []
    for block in _blocks(_text(), "bash"):
        for line in block.splitlines():
            line = line.split(" #")[0].strip() if not line.lstrip().startswith("#") else ""
            out += [c.strip() for c in line.split("&&") if c.strip()]
    return out


def _dualkin(command: str, folder: Path) -> tuple[int, str, str]:
    argv = shlex.split(command)
    assert argv[0] in ("dualkin", ".venv/bin/dualkin"), command
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv[1:])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def ran(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """Run every command of the README in one empty folder, in order."""
    pytest.importorskip("matplotlib", reason="the examples draw figures")
    pytest.importorskip("plotly", reason="the examples write an interactive page")
    folder = tmp_path_factory.mktemp("readme")
    printed: dict[str, str] = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        for command in _commands():
            if command in SETUP:
                continue
            if command.startswith("mkdir -p "):
                for d in shlex.split(command)[2:]:
                    (folder / d).mkdir(parents=True, exist_ok=True)
                continue
            code, out, err = _dualkin(command, folder)
            assert code == 0, (command, err, out)
            printed[command] = out
    return folder, printed


def test_every_command_is_known() -> None:
    commands = _commands()
    assert len(commands) >= 10  # the parser found the blocks
    for c in commands:
        assert (c in SETUP or c.startswith(("dualkin ", ".venv/bin/dualkin ", "mkdir -p "))), c


def test_every_readme_command_runs_in_an_empty_folder(ran: tuple[Path, dict[str, str]]) -> None:
    folder, printed = ran
    assert set(printed) == {c for c in _commands() if c not in SETUP
                            and not c.startswith("mkdir")}
    for name in ("arm.c3d", "arm.trc", "poses.npy", "robot.csv", "camera.csv", "arm.png",
                 "arm.html", "elbow.csv", "screws.csv", "dualkin-demo.png", "study.csv"):
        assert (folder / name).is_file(), name


def test_the_recording_example_prints_what_the_readme_shows(
        ran: tuple[Path, dict[str, str]]) -> None:
    section = _section("A helical axis from a recording")
    axes = [c for c in _blocks(section, "bash")[0].splitlines() if c.startswith("dualkin axes")]
    assert len(axes) == 1
    # every line the README shows is printed (the README abridges, it does not invent)
    shown = [line for line in _blocks(section, "")[0].splitlines() if line.strip()]
    printed = ran[1][axes[0]].splitlines()
    for line in shown:
        assert line in printed, line


def test_commands_in_the_text_are_run() -> None:
    """A full command line quoted in the prose (with a file name) is one of the commands run:
    no example the user cannot run word for word."""
    run = " \n".join(_commands())
    text = re.sub(r"```.*?```", "", _text(), flags=re.S)
    for span in re.findall(r"`(dualkin [^`]+)`", text):
        if re.search(r"\.(c3d|trc|csv|json|npy|png|html|parquet|txt)\b", span):
            assert span in run, span


def test_readme_names_no_path_outside_the_repository() -> None:
    text = _text()
    assert "../" not in text and "/work/" not in text and "shared/data" not in text


def test_readme_names_the_docs_build_command() -> None:
    section = _section("Documentation")
    assert "python -m sphinx -W --keep-going -b html docs docs/_build/html" in section
