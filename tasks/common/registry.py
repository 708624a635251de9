"""Registry of task constructors: names, tags and `load` with helpful errors."""

import difflib
import inspect
from collections.abc import Callable

_CONSTRUCTORS: dict[str, Callable] = {}
_SETTINGS: dict[str, Callable] = {}
_TAGS: dict[str, set[str]] = {}


def register(name: str, *tags: str, settings: Callable | None = None):
    """Decorator registering a zero-argument-capable task constructor under `name`;
    `settings` is the callable whose keyword parameters are the task's settings (the task
    class a constructor of `**kwargs` passes them to; default: the constructor itself)."""

    def decorator(constructor: Callable) -> Callable:
        if name in _CONSTRUCTORS:
            raise ValueError(f"task {name!r} is registered twice")
        _CONSTRUCTORS[name] = constructor
        _SETTINGS[name] = settings or constructor
        for tag in tags:
            _TAGS.setdefault(tag, set()).add(name)
        return constructor

    return decorator


def names() -> tuple[str, ...]:
    """All registered task names, in registration order."""
    return tuple(_CONSTRUCTORS)


def tags() -> tuple[str, ...]:
    """All tags in use."""
    return tuple(sorted(_TAGS))


def names_by_tag(tag: str) -> tuple[str, ...]:
    """Registered names carrying `tag`, in registration order.

    Raises:
        ValueError: the tag is unknown.
    """
    if tag not in _TAGS:
        raise ValueError(f"unknown tag {tag!r}; known tags: {', '.join(tags())}")
    return tuple(name for name in _CONSTRUCTORS if name in _TAGS[tag])


def constructor(name: str) -> Callable:
    """The constructor registered under `name`.

    Raises:
        ValueError: the name is unknown; the message names the closest registered names.
    """
    try:
        return _CONSTRUCTORS[name]
    except KeyError:
        close = difflib.get_close_matches(str(name), list(_CONSTRUCTORS), n=3, cutoff=0.4)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise ValueError(
            f"unknown task {name!r}.{hint} Registered tasks: {', '.join(_CONSTRUCTORS)}"
        ) from None


def check_settings(name: str, settings: dict) -> None:
    """Raises ValueError naming the settings task `name` does not take (before it is built, so
    that a TypeError raised while building is the task's own, not reported as a bad name)."""
    constructor(name)
    parameters = inspect.signature(_SETTINGS[name]).parameters.values()
    if any(p.kind is p.VAR_KEYWORD for p in parameters):
        return
    keyword = (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    known = [p.name for p in parameters if p.kind in keyword and p.default is not p.empty]
    unknown = sorted(set(settings) - set(known))
    if unknown:
        raise ValueError(
            f"bad settings for task {name!r}: unknown {', '.join(map(repr, unknown))}; "
            f"it takes {', '.join(known)}"
        )
