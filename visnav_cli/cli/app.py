"""The typer application and its ``simulate`` sub-group; commands register themselves.

:class:`VisnavGroup` runs every command line: a usage error (a missing option, a bad choice,
a value that is not a number) is one ``visnav: error: ...`` line naming the flag, exit code 2,
without click's usage block; the exit codes of the commands (``typer.Exit``) pass through.
"""

from __future__ import annotations

import functools
import re
import sys
import warnings
from collections.abc import Sequence
from typing import Annotated, Any, cast

import typer
from typer._click import exceptions as click_exceptions
from typer.core import TyperGroup

from visnav_cli.cli.common import one_line, warn
from visnav_cli.errors import VisnavWarning

#: ``-h`` as well as ``--help``, on every command (sub-commands inherit the context settings).
CONTEXT = {"help_option_names": ["-h", "--help"]}


def _flag(param: Any) -> str:
    """How the user names ``param``: its long option (``--output``), or an argument's metavar."""
    if param.param_type_name == "argument":
        return cast(str, param.metavar or param.name.upper())
    return cast(str, next((opt for opt in param.opts if opt.startswith("--")), param.opts[0]))


def _sentence(text: str) -> str:
    """Click's message in our style: no 'Value error, ' prefix, lower-case start, no final period."""
    text = re.sub(r"^Value error, ", "", text.strip()).rstrip(".")
    return text[:1].lower() + text[1:]


def usage_message(e: click_exceptions.ClickException) -> str:
    """One line for a click error, naming the flag it is about."""
    param = getattr(e, "param", None)
    if isinstance(e, click_exceptions.MissingParameter) and param is not None:
        return f"missing {param.param_type_name} {_flag(param)}"
    if isinstance(e, click_exceptions.BadParameter) and param is not None:
        choices = param.type_descriptor.choices
        given = re.match(r"^(?:Value error, )?(.*) is not one of ", e.message)
        if choices and given:
            return f"{_flag(param)} must be one of {', '.join(map(str, choices))}, got {given[1]}"
        return f"{_flag(param)}: {_sentence(e.message)}"
    if isinstance(e, click_exceptions.NoSuchOption) and e.possibilities:
        return f"{_sentence(e.message)} (did you mean {', '.join(sorted(e.possibilities))}?)"
    return _sentence(e.format_message())


def _show_warning(shown: Any, said: set[str], message: Warning | str, category: type[Warning], *args: Any) -> None:
    """A VisnavWarning as our one warning line, once per command (``said``); any other warning as
    Python shows it (``shown``)."""
    if issubclass(category, VisnavWarning):
        if str(message) not in said:
            said.add(str(message))
            warn(str(message))
    else:
        shown(message, category, *args)


class VisnavGroup(TyperGroup):
    """The top-level group: click errors as one line of ours, exit codes passed through."""

    # windows_expand_args, a keyword of TyperGroup.main's, reaches it through **extra
    def main(  # type: ignore[override]
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        try:
            with warnings.catch_warnings():  # a VisnavWarning is one "visnav: warning:" line
                warnings.simplefilter("always", VisnavWarning)
                warnings.showwarning = functools.partial(_show_warning, warnings.showwarning, set())
                code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click_exceptions.NoArgsIsHelpError as e:  # no arguments at all: the help
            e.show()
            code = e.exit_code
        except click_exceptions.ClickException as e:
            typer.echo(f"visnav: error: {one_line(usage_message(e))}", err=True)
            code = e.exit_code
        except typer.Abort:
            typer.echo("visnav: aborted", err=True)
            code = 1
        code = code if isinstance(code, int) else 0  # a command's return value is None
        if not standalone_mode:
            return code
        sys.exit(code)


app = typer.Typer(
    name="visnav",
    help="Visual-memory (teach and repeat) navigation with wide field-of-view cameras.\n\n"
    "Run 'visnav COMMAND -h' for a command's options and an example.",
    cls=VisnavGroup,
    context_settings=CONTEXT,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
simulate_app = typer.Typer(
    help="Generate synthetic datasets.", no_args_is_help=True, rich_markup_mode=None, context_settings=CONTEXT
)
app.add_typer(simulate_app, name="simulate")


def package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version  # (only --version needs it)

    try:
        return version("visnav")
    except PackageNotFoundError:  # run from a source tree that is not installed
        from visnav_cli import __version__

        return __version__


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"visnav {package_version()}")
        raise typer.Exit()


@app.callback()
def _top(
    show_version: Annotated[
        bool, typer.Option("--version", is_eager=True, callback=_print_version, help="Print the version and exit.")
    ] = False,
) -> None:
    """Visual-memory (teach and repeat) navigation with wide field-of-view cameras."""
