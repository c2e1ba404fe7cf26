"""SUMO's command-line options, as `sumo --help` lists them, and the check of `extra_args`.

A run writes only into its output folder, so `extra_args` may not ask SUMO to write a file
(an output, a log, a saved configuration or state): SUMO would write it wherever its path
points. The table of options is read once per process from the installed SUMO itself, so it
follows SUMO's version.
"""

from __future__ import annotations

import contextlib
import functools
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path as FilePath

from localmotion.backends.sumo.errors import import_sumo
from localmotion.hints import did_you_mean

# `  -c, --configuration-file FILE   Loads …`: short name, long name, value type (none: a flag)
_OPTION_LINE = re.compile(r"^  (?:(-\w), )?(--[\w.-]+)(?: ([A-Z]+(?:\[\])?))?(?: {2,}|$)")
_SECTION_LINE = re.compile(r"^([A-Za-z][\w ]*) Options:$")
# Sections whose FILE options SUMO writes (the input and GUI sections' files are read).
WRITING_SECTIONS = ("Output", "Report", "Configuration")
READ_IN_THOSE = frozenset({"--configuration-file"})
# Options that name files SUMO writes although `--help` calls them STR.
WRITING_STR_OPTIONS = frozenset(
    {"--output-prefix", "--output-suffix", "--device.ssm.file", "--device.toc.file"}
)
FLAG_VALUES = ("true", "false", "TRUE", "FALSE", "True", "False", "on", "off", "yes", "no")


def sumo_binary(gui: bool) -> str:
    """The `sumo` (or `sumo-gui`) executable, from the eclipse-sumo wheel if installed."""
    name = "sumo-gui" if gui else "sumo"
    with contextlib.suppress(ImportError):
        import sumo  # the eclipse-sumo wheel

        candidate = FilePath(sumo.SUMO_HOME) / "bin" / name
        if candidate.exists():
            return str(candidate)
    return str(import_sumo("sumolib").checkBinary(name))


@dataclass(frozen=True)
class SumoOption:
    """One option of `sumo --help`."""

    name: str  # the long name, '--fcd-output'
    kind: str | None  # its value's type (FILE, STR, TIME…), None for a flag
    section: str  # 'Output', 'Report'…

    @property
    def writes(self) -> bool:
        """Whether its value is a file SUMO writes."""
        if self.name in WRITING_STR_OPTIONS:
            return True
        if self.kind != "FILE" or self.name in READ_IN_THOSE or self.name.endswith("input-file"):
            return False
        return self.section in WRITING_SECTIONS or self.name.endswith((".output", "-output"))


@functools.cache
def sumo_options() -> dict[str, SumoOption]:
    """Every option of the installed `sumo`, by long and by short name."""
    text = subprocess.run(
        [sumo_binary(False), "--help"], capture_output=True, text=True, check=False, timeout=60
    ).stdout
    options: dict[str, SumoOption] = {}
    section = ""
    for line in text.splitlines():
        if heading := _SECTION_LINE.match(line):
            section = heading.group(1)
        elif found := _OPTION_LINE.match(line):
            short, name, kind = found.groups()
            option = SumoOption(name, kind, section)
            options[name] = option
            if short:
                options[short] = option
    return options


def check_extra_args(args: tuple[str, ...]) -> None:
    """A `ValueError` (one line) for an unknown option, an option without its value, or one
    that writes a file."""
    options = sumo_options()
    index = 0
    while index < len(args):
        arg = args[index]
        name, has_value, _ = arg.partition("=")
        option = options.get(name)
        if option is None:
            hint = did_you_mean(name, [n for n in options if n.startswith("--")])
            raise ValueError(f"{arg!r} is not an option of `sumo --help`.{hint}")
        if option.writes:
            raise ValueError(
                f"{option.name} writes a file, and a run writes only into its output folder; "
                "leave SUMO's outputs out of extra_args"
            )
        following = args[index + 1] if index + 1 < len(args) else None
        if option.kind is not None and not has_value:
            if following is None or _is_option(following, options):
                raise ValueError(f"{arg} needs a value ({option.kind})")
            index += 1
        elif option.kind is None and not has_value and following in FLAG_VALUES:
            index += 1
        index += 1


def _is_option(arg: str, options: dict[str, SumoOption]) -> bool:
    return arg.partition("=")[0] in options
