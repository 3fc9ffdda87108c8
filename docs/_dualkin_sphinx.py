"""Two small Sphinx additions of the dualkin documentation (no dependency beyond Sphinx).

``.. dualkin-cli::``
    The command-line reference, generated from the ``argparse`` parser of ``dualkin`` itself
    (:func:`dualkin.cli.build_parser`): one section per subcommand with its usage, description,
    every option and its help, and the example of its epilog.  It cannot drift from the code.

API names in the guides become links
    Inline code in the guides that names a public object — ``dk.segment_poses``,
    ``dualkin.io.read_markers``, ``MarkerData.rows_of_frames`` — is turned into a
    cross-reference to its API page (a ``py:obj`` reference, resolved like ``:py:obj:``).
    Names that are not public, options, and code that is not a name are left alone.
"""

from __future__ import annotations

import argparse
import re
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx import addnodes
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

# ------------------------------------------------------------------ the CLI reference


def _rst_escape(text: str) -> str:
    for ch in ("\\", "*", "`", "|", "_"):
        text = text.replace(ch, "\\" + ch)
    return text


def _option_lines(action: argparse.Action) -> list[str]:
    if action.option_strings:
        names = ", ".join(f"``{o}``" for o in action.option_strings)
        if action.nargs != 0:
            metavar = action.metavar or (action.dest.upper() if action.choices is None else
                                         "{" + ",".join(map(str, action.choices)) + "}")
            if isinstance(metavar, tuple):
                metavar = " ".join(metavar)
            names += f" ``{metavar}``"
    else:
        names = f"``{action.metavar or action.dest}``"
    help_text = action.help or ""
    if help_text == argparse.SUPPRESS:
        return []
    if "%(default)" in help_text:
        help_text = help_text % {"default": action.default}
    lines = [f"* {names}"]
    if help_text:
        lines[0] += " — " + _rst_escape(help_text)
    if action.choices is not None and action.option_strings:
        lines[0] += " (one of: " + ", ".join(f"``{c}``" for c in action.choices) + ")"
    return lines


def cli_reference_rst() -> list[str]:
    """The reStructuredText of the CLI reference, from the live parser."""
    from dualkin.cli import build_parser

    parser = build_parser()
    subparsers = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    lines = [_rst_escape(parser.description or ""), ""]
    for sub in subparsers:
        helps = {c.dest: c.help for c in sub._choices_actions}
        for name, p in sub.choices.items():
            title = f"dualkin {name}"
            lines += [title, "-" * len(title), ""]
            if helps.get(name):
                lines += [f"*{_rst_escape(helps[name])}*", ""]
            usage = p.format_usage().strip()
            usage = re.sub(r"^usage:\s*", "", usage)
            lines += [".. code-block:: text", ""]
            lines += ["   " + ln for ln in usage.splitlines()] + [""]
            if p.description:
                lines += [_rst_escape(p.description), ""]
            positionals = [a for a in p._actions if not a.option_strings]
            options = [a for a in p._actions if a.option_strings
                       and not isinstance(a, argparse._HelpAction)]
            for heading, acts in (("Arguments", positionals), ("Options", options)):
                body = [ln for a in acts for ln in _option_lines(a)]
                if body:
                    lines += [f"**{heading}**", "", *body, ""]
            if p.epilog:
                lines += [_rst_escape(p.epilog), ""]
    return lines


class DualkinCLI(SphinxDirective):
    """``.. dualkin-cli::`` — the reference of every subcommand, from the parser."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        node = nodes.section()
        node.document = self.state.document
        source = self.get_source_info()[0] or "cli"
        content = StringList(cli_reference_rst(), source=source)
        nested_parse_with_titles(self.state, content, node)
        return node.children


# ------------------------------------------------------------------ API names as links
_NAME = re.compile(r"^(?:(dk|dualkin)\.)?([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)"
                   r"(?:\(.*\))?$")


def _public_target(text: str) -> str | None:
    """The documented full name that inline code ``text`` names, or None."""
    import dualkin
    import dualkin.demo
    import dualkin.io
    import dualkin.plot

    m = _NAME.match(text.strip())
    if m is None:
        return None
    prefix, dotted = m.groups()
    parts = dotted.split(".")
    modules = {"io": dualkin.io, "plot": dualkin.plot, "demo": dualkin.demo}
    if parts[0] in modules and len(parts) > 1:  # dk.io.read_markers, dualkin.plot.axes_figure
        mod, mod_name, rest = modules[parts[0]], f"dualkin.{parts[0]}", parts[1:]
    else:
        mod, mod_name, rest = dualkin, "dualkin", parts
        if prefix is None and rest[0] not in dualkin.__all__:  # MarkerData.frames: dualkin.io
            for name, m in modules.items():
                if rest[0] in m.__all__:
                    mod, mod_name = m, f"dualkin.{name}"
                    break
    if rest[0] not in getattr(mod, "__all__", ()):
        return None
    obj: Any = getattr(mod, rest[0])
    if prefix is None and (len(rest) < 2 or not isinstance(obj, type)):
        return None  # a bare word: only Class.member is unambiguous enough
    for attr in rest[1:]:
        if attr.startswith("_") or not hasattr(obj, attr):
            return None
        obj = getattr(obj, attr)
    return ".".join([mod_name, *rest])


def _link_api_names(app: Sphinx, doctree: nodes.document) -> None:
    docname = app.env.docname
    if docname.startswith(("api/", "auto_examples/")):
        return
    for lit in list(doctree.findall(nodes.literal)):
        if isinstance(lit.parent, (nodes.reference, addnodes.pending_xref)):
            continue
        target = _public_target(lit.astext())
        if target is None:
            continue
        ref = addnodes.pending_xref("", refdomain="py", reftype="obj", reftarget=target,
                                    refexplicit=True, refwarn=False, refdoc=docname)
        ref += nodes.literal(lit.astext(), lit.astext(), classes=["xref", "py", "py-obj"])
        lit.replace_self(ref)


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("dualkin-cli", DualkinCLI)
    app.connect("doctree-read", _link_api_names)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
