"""The command-line front of every entry point: tyro parsing, and one clear line per error.

`run(main, Config)` parses the flags into `Config`, calls `main` and turns the errors a user
can cause (bad settings, missing or unusable files, a run directory in the way) into one line
on stderr and exit status 2, instead of a traceback. `--debug` keeps the traceback.
"""

import sys
from collections.abc import Callable

import tyro

from experiments import presets

# The errors of bad input; anything else is a bug and keeps its traceback.
USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, RuntimeError, OSError, KeyError)


def run(main: Callable, config_type=None, argv: list[str] | None = None):
    """Parses `argv` (default: the process's) into `config_type` and calls `main` with it.

    Returns:
        What `main` returns.

    Raises:
        SystemExit: status 2 after printing `error: ...` for a bad input; 130 on Ctrl-C.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [arg for arg in argv if arg != "--debug"]
    try:
        if config_type is None:
            if argv:
                tyro.cli(lambda: None, args=argv)  # rejects unknown flags, serves --help
            return main()
        return main(tyro.cli(config_type, args=argv, default=_preset_default(config_type, argv)))
    except KeyboardInterrupt:
        if debug:
            raise
        print("interrupted; a run resumes from its last checkpoint with --resume", file=sys.stderr)
        raise SystemExit(130) from None
    except USER_ERRORS as error:
        if debug:
            raise
        message = " ".join(str(error).split()) or type(error).__name__
        print(f"error: {message} (--debug shows the traceback)", file=sys.stderr)
        raise SystemExit(2) from None


def _preset_default(config_type, argv: list[str]):
    """The defaults `--preset NAME` gives `config_type` (None without the flag, or for a config
    without a `preset` setting, where tyro refuses the flag)."""
    name = presets.preset_in(argv)
    if name is None or "preset" not in getattr(config_type, "__dataclass_fields__", {}):
        return None
    return presets.apply(config_type(), name)
