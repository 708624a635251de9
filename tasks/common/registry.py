"""Registry of task constructors: names, tags and `load` with helpful errors."""

import difflib
from collections.abc import Callable

_CONSTRUCTORS: dict[str, Callable] = {}
_TAGS: dict[str, set[str]] = {}


def register(name: str, *tags: str):
    """Decorator registering a zero-argument-capable task constructor under `name`."""

    def decorator(constructor: Callable) -> Callable:
        if name in _CONSTRUCTORS:
            raise ValueError(f"task {name!r} is registered twice")
        _CONSTRUCTORS[name] = constructor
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
