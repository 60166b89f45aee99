"""The engine's command-line options, generated from the core's parameter table: one flag per
parameter (the Python API's names with dashes), its type and bounds from the table, its help with
the defaults of the preset in use; ``treeik run``, ``solve`` and ``config`` take them."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

from treeik import _args, schema
from treeik._core import TreeikError


def param_type(p: schema.Parameter, preset: str) -> Callable[[str], Any]:
    """The argparse type of a table parameter: parse the text, then the table's own check (one message form)."""

    def parse(text: str) -> Any:
        v: Any
        try:
            if p.type == "int":
                v = int(text)
            elif p.type == "float":
                v = float(text)
            elif p.type == "paths":
                v = [x.strip().upper() for x in text.split(",") if x.strip()] or None
            else:
                v = text
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if p.type == 'int' else 'a number'}") from None
        if p.type == "choice" and v not in p.choices:
            try:  # an old name (alias) the core still accepts
                schema.core().check_config(schema.preset_name(preset), {p.name: v})
            except TreeikError:
                raise argparse.ArgumentTypeError(f"invalid choice: {v!r} (choose from {', '.join(p.choices)})") from None
        try:
            schema.check_types({p.name: v})
        except TreeikError as e:
            raise argparse.ArgumentTypeError(str(e).split(": ", 1)[-1]) from None
        return v

    parse.__name__ = p.type  # argparse names the type in its messages
    return parse


def show_default(v: Any) -> str:
    """A default as the help shows it (none, on/off, P,P,...)."""
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "on" if v else "off"
    if isinstance(v, list):
        return ",".join(v)
    return str(v)


def add_engine_options(p: argparse.ArgumentParser, preset: str = schema.DEFAULT_PRESET) -> None:
    """The parameters every run takes, generated from the core's parameter table (the same names as
    the Python API, with dashes); the help shows ``preset``'s defaults."""
    try:
        shown = schema.preset_name(preset)
    except TreeikError:
        shown = schema.DEFAULT_PRESET  # an unknown --preset is refused when the options are parsed
    presets = ", ".join(f"{x['name']} ({x['help']})" for x in schema.presets())
    g = p.add_argument_group(f"run parameters (defaults shown: the {shown} preset's)")
    g.add_argument(
        "--preset",
        choices=schema.preset_choices(),
        default=schema.DEFAULT_PRESET,
        help=f"{presets}; default {schema.DEFAULT_PRESET}",
    )
    g.add_argument("--seed", type=_args.seed, help="64-bit seed (random if omitted; always reported)")
    for par in schema.parameters():
        default = show_default(par.default(shown))
        bounds = f"; range {par.bounds_text()}" if par.bounds_text() else ""
        if par.type == "bool":
            g.add_argument(par.flag, action=argparse.BooleanOptionalAction, default=None, help=f"{par.help} (default {default})")
            continue
        metavar = {"int": "N", "float": "X", "paths": "P,P,..."}.get(par.type)
        if par.type == "choice":
            metavar = "{" + ",".join(par.choices) + "}"
        g.add_argument(par.flag, type=param_type(par, preset), metavar=metavar, help=f"{par.help} (default {default}{bounds})")


def engine_params(args: argparse.Namespace) -> dict[str, object]:
    """Engine keyword arguments from parsed options (only those given)."""
    return {p.name: getattr(args, p.name) for p in schema.parameters() if getattr(args, p.name, None) is not None}


def preset_in(argv: Sequence[str]) -> str:
    """The ``--preset`` named on a command line (before parsing it: the help shows its defaults)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--preset", default=schema.DEFAULT_PRESET)
    known, _ = pre.parse_known_args(list(argv))
    return str(known.preset)
