"""Reading the deployment files the way Docker does, as far as the tests need it.

There is no Docker engine here, so this module does the small part of Compose and of the
Dockerfile frontend the checks rely on: strict YAML loading (duplicate keys are an error, as in
Compose), variable interpolation (``${VAR}``, ``${VAR:-default}``, ``${VAR:?error}``, ``$$``), a
line-level Dockerfile parser, and matching a ``hexatest ...`` command line against the real
``argparse`` parser of ``server/cli.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import shlex
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[2]
COMPOSE_FILE = REPO / "docker-compose.yml"
DOCKERFILE = REPO / "Dockerfile"
DOCKERIGNORE = REPO / ".dockerignore"
SCHEMA_FILE = Path(__file__).with_name("compose-spec.json")

# ${NAME}, ${NAME:-default}, ${NAME-default}, ${NAME:?error}, ${NAME?error}; $$ is a literal $.
_VAR = re.compile(r"\$\$|\$\{(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?:(?P<op>:?[-?])(?P<arg>[^}]*))?\}")
_BARE_VAR = re.compile(r"(?<!\$)\$(?:[A-Za-z_]|\{(?![A-Za-z_]))")


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys (PyYAML keeps the last one; Compose refuses)."""


def _mapping(loader: _StrictLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    keys = [
        loader.construct_object(k, deep=True)
        for k, _ in node.value
        if k.tag != "tag:yaml.org,2002:merge"
    ]
    dupes = sorted({str(k) for k in keys if keys.count(k) > 1})
    if dupes:
        raise yaml.constructor.ConstructorError(
            None, None, f"duplicate keys {dupes}", node.start_mark
        )
    return loader.construct_mapping(node, deep=True)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def load_yaml(text: str) -> Any:
    return yaml.load(text, Loader=_StrictLoader)


class MissingVariable(Exception):
    """A ``${VAR:?error}`` reference with VAR unset (Compose refuses to start)."""


def interpolate(value: Any, env: Mapping[str, str]) -> Any:
    """``value`` with every string interpolated from ``env``, as Compose does before it runs."""
    if isinstance(value, dict):
        return {k: interpolate(v, env) for k, v in value.items()}
    if isinstance(value, list):
        return [interpolate(v, env) for v in value]
    if not isinstance(value, str):
        return value

    def sub(m: re.Match[str]) -> str:
        if m.group(0) == "$$":
            return "$"
        name, op, arg = m.group("name"), m.group("op"), m.group("arg")
        current = env.get(name)
        missing = current is None or (current == "" and op is not None and op.startswith(":"))
        if op is None:
            return current or ""
        if op.endswith("-"):
            return arg if missing else str(current)
        if missing:
            raise MissingVariable(f"{name}: {arg}")
        return str(current)

    return _VAR.sub(sub, value)


def references(value: Any) -> Iterator[re.Match[str]]:
    """Every ``${...}`` reference in the strings of ``value``."""
    if isinstance(value, dict):
        for v in value.values():
            yield from references(v)
    elif isinstance(value, list):
        for v in value:
            yield from references(v)
    elif isinstance(value, str):
        yield from (m for m in _VAR.finditer(value) if m.group(0) != "$$")


def bare_references(value: str) -> list[str]:
    """``$VAR`` references without braces (the file uses ``${VAR}`` only)."""
    return [value[m.start() : m.start() + 20] for m in _BARE_VAR.finditer(value)]


# --- Dockerfile -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Instruction:
    keyword: str  # upper case: FROM, RUN, CMD, ...
    args: str  # the rest of the logical line, continuations joined
    line: int


def parse_dockerfile(text: str) -> list[Instruction]:
    """Logical instructions: comments dropped, backslash continuations joined."""
    out: list[Instruction] = []
    buf: list[str] = []
    start = 0
    for n, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not buf and (not stripped or stripped.startswith("#")):
            continue
        if buf and stripped.startswith("#"):
            continue  # comment lines inside a continuation are dropped by the frontend
        if not buf:
            start = n
        if stripped.endswith("\\"):
            buf.append(stripped[:-1].strip())
            continue
        buf.append(stripped)
        keyword, _, args = " ".join(p for p in buf if p).partition(" ")
        out.append(Instruction(keyword.upper(), args.strip(), start))
        buf = []
    if buf:
        raise ValueError(f"Dockerfile ends inside a continuation (line {start})")
    return out


def command_form(args: str) -> list[str]:
    """CMD/ENTRYPOINT arguments: the exec (JSON) form, or the shell form as ``sh -c``."""
    if args.startswith("["):
        value = json.loads(args)
        if not (isinstance(value, list) and all(isinstance(a, str) for a in value)):
            raise ValueError(f"exec form must be a JSON list of strings: {args}")
        return value
    return ["/bin/sh", "-c", args]


def healthcheck_form(args: str) -> tuple[dict[str, str], list[str] | None]:
    """HEALTHCHECK ``--opt=value ... CMD ...`` as (options, command); NONE gives no command."""
    options: dict[str, str] = {}
    rest = args
    while rest.startswith("--"):
        opt, _, rest = rest.partition(" ")
        key, _, val = opt[2:].partition("=")
        options[key] = val
        rest = rest.lstrip()
    keyword, _, cmd = rest.partition(" ")
    if keyword.upper() == "NONE":
        return options, None
    if keyword.upper() != "CMD":
        raise ValueError(f"HEALTHCHECK needs CMD or NONE: {args}")
    return options, command_form(cmd.strip())


# --- commands ---------------------------------------------------------------------------------


def compose_command(test_or_command: str | list[str]) -> list[str]:
    """A Compose ``command``/``entrypoint`` or healthcheck ``test`` as an argv."""
    if isinstance(test_or_command, str):
        return shlex.split(test_or_command)
    argv = list(test_or_command)
    if argv and argv[0] == "CMD":
        return argv[1:]
    if argv and argv[0] == "CMD-SHELL":
        return ["/bin/sh", "-c", " ".join(argv[1:])]
    return argv


def hexatest_invocations(argv: list[str]) -> list[list[str]]:
    """The ``hexatest ...`` command lines in an argv (directly, or inside ``sh -c SCRIPT``)."""
    if not argv:
        return []
    if argv[0].rsplit("/", 1)[-1] in {"sh", "bash"} and "-c" in argv:
        script = argv[argv.index("-c") + 1]
        found = []
        for part in re.split(r"&&|\|\||;|\|", script):
            words = shlex.split(part)
            if words and words[0].rsplit("/", 1)[-1] == "hexatest":
                found.append(words)
        return found
    if argv[0].rsplit("/", 1)[-1] == "hexatest":
        return [argv]
    return []


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def check_hexatest(parser: argparse.ArgumentParser, argv: list[str], where: str) -> str | None:
    """Why ``argv`` (``hexatest SUB ...``) is not a command of ``parser``, or None if it is.

    The subcommand must exist and every option must be one it declares; then the whole line
    must parse (values of the right type and choice).
    """
    subs = subcommands(parser)
    if len(argv) < 2:
        return f"{where}: `{shlex.join(argv)}` names no subcommand"
    name = argv[1]
    if name not in subs:
        return (
            f"{where} runs `hexatest {name}`, but server/cli.py's build_parser() has no "
            f"`{name}` subcommand (it has: {', '.join(sorted(subs))})"
        )
    known = subs[name]._option_string_actions
    for word in argv[2:]:
        if word.startswith("-") and word.split("=", 1)[0] not in known:
            options = ", ".join(sorted(o for o in known if o.startswith("--")))
            return f"{where}: `hexatest {name}` has no option {word} (it has: {options})"
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            parser.parse_args(argv[1:])
    except SystemExit:
        return f"{where}: `{shlex.join(argv)}` does not parse: {err.getvalue().strip()}"
    return None
