"""Every public function, method and class of ``diagrams`` has a numpydoc docstring
whose sections agree with its signature.

The idea is python-control's ``control/tests/docstrings_test.py``: walk the package,
and for each public object compare what the docstring documents with what
``inspect.signature`` says.  For every module of the package (found with
:func:`pkgutil.walk_packages`) and every public object *defined* in it (name not
starting with ``_`` and ``obj.__module__ == module.__name__``, so re-exports are
checked once, where they live):

1. functions, methods, properties and classes have a docstring of their own
   (an inherited one, e.g. a Drake base-class method's, does not count);
2. a function or method with parameters other than ``self``/``cls`` has a
   "Parameters" section (numpydoc's "Other Parameters" counts too), and the
   documented names are exactly the signature's: none missing, none extra.
   ``a, b : float`` documents several names at once; ``*args``/``**kwargs`` may be
   written with or without their stars (or escaped, ``\\*args``); keyword-only
   parameters count like any other;
3. no "Raises"/"Warns"/"Returns"/"Yields" entry is a signature parameter, and every
   "Raises"/"Warns" entry looks like an exception class name (``ValueError``,
   ``diagrams.config.scenario.ScenarioError``).  This is the bug that was found:
   ``reference, controller`` listed under "Raises" in a ``simulate`` docstring,
   so that numpydoc read the two parameters as exception types.

Classes: a class's constructor parameters (its own ``__init__``, or ``__new__``)
may be documented in the class docstring or in ``__init__``'s docstring, numpydoc
accepts both.  A dataclass's generated ``__init__`` and a NamedTuple's generated
``__new__`` are exempt, so field-only classes need only a docstring (their fields
usually sit under "Attributes").  Properties need only a docstring.

Methods are those written in the module: a function that a library puts on the class
(pydrake's ``TemplateSystem`` adds ``ToAutoDiffXd`` and the like) is not checked.  A
name a module defines lazily, in a module ``__getattr__`` (``ModalController``), is
checked when it has been defined by the time the module's case runs.

numpydoc's own warnings while parsing (an unknown section name, an underline of the
wrong length) are reported as well, since they mean a section numpydoc did not read.
The house's "Input ports"/"Output ports" sections of a Drake system's docstring are
the one exception (``HOUSE_SECTIONS``): numpydoc does not know them, and they hold no
parameters.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import pkgutil
import re
import typing
import warnings

import pytest
from numpydoc.docscrape import NumpyDocString

import diagrams

# The command-line modules are being rewritten on another branch; they are checked
# from the day their new layout lands: delete these entries (and nothing else) then.
# A module is skipped when its name is one of these or lies inside one of them.
KNOWN_CLI_MODULES = ()


def _skipped(module_name: str) -> bool:
    return any(module_name == m or module_name.startswith(m + ".") for m in KNOWN_CLI_MODULES)


def package_modules() -> list[str]:
    """Names of the modules of ``diagrams`` to check, in a stable order.

    ``__main__`` modules are left out: importing one runs the program.
    """
    names = [diagrams.__name__]
    for info in pkgutil.walk_packages(diagrams.__path__, prefix=diagrams.__name__ + "."):
        if info.name.rsplit(".", 1)[-1] == "__main__":
            continue
        names.append(info.name)
    return sorted(n for n in names if not _skipped(n))


# Sections of the house style that numpydoc does not know (a LeafSystem's ports);
# numpydoc's "Unknown section" warning for them is not a problem.
HOUSE_SECTIONS = ("Input Ports", "Output Ports")

# An exception's name, optionally qualified by its module: ValueError, pkg.mod.MyError.
_EXCEPTION_NAME = re.compile(r"^(?:[A-Za-z_]\w*\.)*[A-Z]\w*$")
# Sections whose entries name exceptions or returned values, never parameters.
_EXCEPTION_SECTIONS = ("Raises", "Warns")
_VALUE_SECTIONS = ("Returns", "Yields")


def _own_doc(obj) -> str | None:
    """The docstring written on obj itself (not inherited), or None."""
    if inspect.isclass(obj):
        doc = obj.__dict__.get("__doc__")
        if doc is not None and _is_generated_class_doc(obj, doc):
            return None
    else:
        doc = getattr(obj, "__doc__", None)
    if doc is None or not doc.strip():
        return None
    return inspect.cleandoc(doc)


def _is_generated_class_doc(cls, doc: str) -> bool:
    """True for the docstring dataclasses and namedtuples make up when there is none."""
    if dataclasses.is_dataclass(cls):
        try:
            made = cls.__name__ + str(inspect.signature(cls)).replace(" -> None", "")
        except (TypeError, ValueError):
            made = None
        if doc == made:
            return True
    if issubclass(cls, tuple) and hasattr(cls, "_fields"):
        if doc == f"{cls.__name__}({', '.join(cls._fields)})":
            return True
    return False


def _split_names(text: str) -> list[str]:
    """'a, b' -> ['a', 'b'];  '\\*args' and '*args' -> 'args'."""
    out = []
    for part in text.split(","):
        part = part.strip().replace("\\", "").lstrip("*").strip()
        if part:
            out.append(part)
    return out


def _signature_names(func, drop_first: bool) -> list[str] | None:
    """Parameter names of func (stars stripped), without self/cls when drop_first."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return None
    params = list(sig.parameters.values())
    if drop_first and params and params[0].kind in (
        inspect.Parameter.POSITIONAL_ONLY,
        inspect.Parameter.POSITIONAL_OR_KEYWORD,
    ):
        params = params[1:]
    return [p.name for p in params]


def _parse(doc: str, where) -> tuple[NumpyDocString | None, list[str]]:
    """Parse a docstring; numpydoc's warnings and errors come back as problems."""
    problems = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            parsed = NumpyDocString(doc)
        except Exception as exc:  # numpydoc raises ValueError for e.g. a repeated section
            return None, [f"numpydoc cannot parse the docstring: {exc}"]
    for w in caught:
        msg = str(w.message).split(" in \n")[0].replace("\n", " ")
        if any(msg == f"Unknown section {s}" for s in HOUSE_SECTIONS):
            continue
        problems.append(f"numpydoc: {msg}")
    return parsed, problems


def _documented(parsed: NumpyDocString) -> list[str]:
    names = []
    for section in ("Parameters", "Other Parameters"):
        for p in parsed[section]:
            names.extend(_split_names(p.name))
    return names


def _section_problems(parsed: NumpyDocString, params: list[str]) -> list[str]:
    """Rule 3: Raises/Warns/Returns/Yields entries that are parameters or not exceptions."""
    problems = []
    for section in _EXCEPTION_SECTIONS:
        for entry in parsed[section]:
            # numpydoc puts a lone 'ValueError' line in .type; 'ValueError : text' in .name
            text = entry.name or entry.type
            for token in re.split(r",|\bor\b", text):
                token = token.strip().strip("`").replace("\\", "").lstrip("*")
                if not token:
                    continue
                if token in params:
                    problems.append(f"parameter {token!r} listed under {section!r}")
                elif not _EXCEPTION_NAME.match(token):
                    problems.append(f"{section!r} entry {token!r} is not an exception class name")
    for section in _VALUE_SECTIONS:
        for entry in parsed[section]:
            names = _split_names(entry.name) if entry.name else _split_names(entry.type)
            for token in names:
                if token in params:
                    problems.append(f"parameter {token!r} listed under {section!r}")
    return problems


def check_callable(func, *, drop_first: bool = False, doc: str | None = None, param_doc_alt: str | None = None) -> list[str]:
    """Problems with one function's docstring (an empty list when it is fine).

    Parameters
    ----------
    func : callable
        The function or method (already unwrapped from staticmethod/classmethod).
    drop_first : bool
        Whether the first positional parameter is self/cls and is not documented.
    doc : str, optional
        The docstring to check; by default func's own.
    param_doc_alt : str, optional
        A second docstring that may hold the Parameters instead (a class's, for its
        ``__init__``): the parameters may be documented in either.
    """
    if doc is None:
        doc = _own_doc(func)
    params = _signature_names(func, drop_first)
    if doc is None and param_doc_alt is None:
        return ["no docstring"]
    if params is None:
        return []
    problems = []
    docs = [d for d in (doc, param_doc_alt) if d is not None]
    parsed_all = []
    for d in docs:
        parsed, msgs = _parse(d, func)
        problems.extend(msgs)
        if parsed is not None:
            parsed_all.append(parsed)
            problems.extend(_section_problems(parsed, params))
    if not params:
        return problems
    with_params = [p for p in parsed_all if p["Parameters"] or p["Other Parameters"]]
    if not with_params:
        return problems + [f"no 'Parameters' section (signature: {', '.join(params)})"]
    documented = _documented(with_params[0])
    missing = [p for p in params if p not in documented]
    extra = [d for d in documented if d not in params]
    repeated = sorted({d for d in documented if documented.count(d) > 1})
    if missing:
        problems.append(f"parameters not documented: {', '.join(missing)}")
    if extra:
        problems.append(f"documented but not in the signature: {', '.join(extra)}")
    if repeated:
        problems.append(f"documented more than once: {', '.join(repeated)}")
    return problems


def _generated_init(cls, init) -> bool:
    """True for a constructor that dataclasses/namedtuple wrote, not the module's author."""
    code = getattr(init, "__code__", None)
    if code is None:
        return True
    module = inspect.getmodule(cls)
    try:
        return code.co_filename != inspect.getfile(module)
    except TypeError:
        return True


def check_class(cls) -> dict[str, list[str]]:
    """Problems per object for a class and its own public methods and properties."""
    out: dict[str, list[str]] = {}
    name = cls.__qualname__
    doc = _own_doc(cls)
    problems = [] if doc is not None else ["no docstring"]
    ctor = None
    for ctor_name in ("__init__", "__new__"):
        if ctor_name in cls.__dict__:
            raw = cls.__dict__[ctor_name]
            raw = getattr(raw, "__func__", raw)
            if inspect.isfunction(raw) and not _generated_init(cls, raw):
                ctor = raw
                break
    if ctor is not None and doc is not None:
        problems.extend(check_callable(ctor, drop_first=True, doc=_own_doc(ctor), param_doc_alt=doc))
    elif doc is not None:
        parsed, msgs = _parse(doc, cls)
        problems.extend(msgs)
    if problems:
        out[name] = problems
    for attr_name, attr in cls.__dict__.items():
        if attr_name.startswith("_"):
            continue
        where = f"{name}.{attr_name}"
        if isinstance(attr, property) or type(attr).__name__ == "cached_property":
            fget = getattr(attr, "fget", None) or getattr(attr, "func", None)
            if _own_doc(attr) is None and (fget is None or _own_doc(fget) is None):
                out[where] = ["no docstring"]
            continue
        if isinstance(attr, staticmethod):
            func, drop = attr.__func__, False
        elif isinstance(attr, classmethod):
            func, drop = attr.__func__, True
        elif inspect.isfunction(attr):
            func, drop = attr, True
        elif inspect.isclass(attr) and attr.__module__ == cls.__module__:
            out.update(check_class(attr))
            continue
        else:
            continue
        func = inspect.unwrap(func)
        if getattr(func, "__module__", None) != cls.__module__:
            continue  # put on the class by a library (pydrake's TemplateSystem adds ToAutoDiffXd, ...)
        msgs = check_callable(func, drop_first=drop)
        if msgs:
            out[where] = msgs
    return out


def public_objects(module) -> list[tuple[str, object]]:
    """(name, object) for the public functions and classes defined in module."""
    seen = set()
    out = []
    for name, obj in vars(module).items():
        if name.startswith("_") or id(obj) in seen:
            continue
        target = inspect.unwrap(obj) if callable(obj) and hasattr(obj, "__wrapped__") else obj
        if not (inspect.isfunction(target) or inspect.isclass(obj)):
            continue
        if getattr(obj, "__module__", None) != module.__name__:
            continue
        seen.add(id(obj))
        out.append((name, obj))
    return out


def _checked_member(cls, attr) -> bool:
    """Whether :func:`check_class` checks this entry of the class's ``__dict__`` (for the count)."""
    if isinstance(attr, property) or type(attr).__name__ == "cached_property":
        return True
    func = attr.__func__ if isinstance(attr, (staticmethod, classmethod)) else attr
    return inspect.isfunction(func) and getattr(inspect.unwrap(func), "__module__", None) == cls.__module__


def check_module(module) -> tuple[int, dict[str, list[str]]]:
    """(number of objects checked, problems per object) for one module."""
    problems: dict[str, list[str]] = {}
    count = 0
    for name, obj in public_objects(module):
        if inspect.isclass(obj):
            found = check_class(obj)
            count += 1 + sum(1 for n, a in obj.__dict__.items() if not n.startswith("_") and _checked_member(obj, a))
            problems.update(found)
        else:
            count += 1
            msgs = check_callable(inspect.unwrap(obj))
            if msgs:
                problems[name] = msgs
    return count, problems


def format_problems(module_name: str, problems: dict[str, list[str]]) -> str:
    lines = [f"{len(problems)} object(s) in {module_name} with docstring problems:"]
    for where, msgs in problems.items():
        lines.append(f"  {module_name}.{where}:")
        lines.extend(f"      - {m}" for m in msgs)
    return "\n".join(lines)


@pytest.mark.parametrize("module_name", package_modules())
def test_docstrings(module_name):
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:  # not a docstring problem, but nothing in it can be checked
        pytest.fail(f"cannot import {module_name} to check its docstrings: {exc!r}", pytrace=False)
    _, problems = check_module(module)
    if problems:
        pytest.fail(format_problems(module_name, problems), pytrace=False)


def test_cli_modules_are_the_only_ones_skipped():
    """The skip list names only the CLI modules, and each still exists (drop it when it goes)."""
    for name in KNOWN_CLI_MODULES:
        assert name in ("diagrams.cli", "diagrams._entry")
        assert importlib.util.find_spec(name) is not None, f"{name} is gone: drop it from KNOWN_CLI_MODULES"
    assert not any(_skipped(m) for m in package_modules())
    assert "diagrams.control.modal" in package_modules()


# --- the checker can fail --------------------------------------------------------------


def _bad_simulate(reference, controller, duration_s, *, dt_s=0.01):
    """Run a simulation (deliberately wrong docstring, for the self-test).

    Parameters
    ----------
    duration_s : float
        How long to run (s).
    gain : float
        Not a parameter of this function.

    Raises
    ------
    reference, controller
        The two parameters, put under Raises by mistake.
    """


def _good_function(a, b, *args, c=1, **kwargs):
    """A correct docstring, for the self-test.

    Parameters
    ----------
    a, b : float
        Two at once.
    *args : float
        With its star.
    c : int, optional
        Keyword-only.
    **kwargs
        With its stars.

    Raises
    ------
    ValueError
        Never, really.
    """


class _GoodClass:
    """A class whose constructor is documented in the class docstring.

    Parameters
    ----------
    x : float
        A value (m).
    """

    def __init__(self, x):
        self.x = x

    @property
    def doubled(self):
        """Twice x (m)."""
        return 2 * self.x

    def scaled(self, k):
        """x times k.

        Parameters
        ----------
        k : float
            The factor.
        """
        return k * self.x


class _BadClass:
    """Constructor parameters documented nowhere."""

    def __init__(self, x, y):
        self.x, self.y = x, y

    def method(self, k):
        return k


def test_checker_reports_a_bad_docstring():
    problems = check_callable(_bad_simulate)
    text = "\n".join(problems)
    assert "parameter 'reference' listed under 'Raises'" in text
    assert "parameter 'controller' listed under 'Raises'" in text
    assert "parameters not documented: reference, controller, dt_s" in text
    assert "documented but not in the signature: gain" in text


class _InitDocumented:
    """A class whose constructor is documented in ``__init__``'s docstring."""

    def __init__(self, x, *, y=0.0):
        """Store them.

        Parameters
        ----------
        x, y : float
            Two values (m).
        """
        self.x, self.y = x, y


@dataclasses.dataclass
class _Fields:
    """A dataclass: its generated ``__init__`` needs no Parameters section.

    Attributes
    ----------
    a : float
    """

    a: float = 0.0


class _Tuple(typing.NamedTuple):
    """A NamedTuple: only the docstring is checked."""

    a: float


@dataclasses.dataclass
class _Undocumented:
    a: float = 0.0


def _returns_its_parameter(theta):
    """Wrap an angle (deliberately wrong docstring, for the self-test).

    Parameters
    ----------
    theta : float
        An angle (rad).

    Returns
    -------
    theta : float
        The same name as the parameter: reported.
    """
    return theta


def test_checker_accepts_a_good_docstring():
    assert check_callable(_good_function) == []
    assert check_class(_GoodClass) == {}
    assert check_class(_InitDocumented) == {}
    assert check_class(_Fields) == {}
    assert check_class(_Tuple) == {}


def test_checker_reports_a_generated_docstring_and_a_returned_parameter():
    assert check_class(_Undocumented) == {"_Undocumented": ["no docstring"]}
    assert check_callable(_returns_its_parameter) == ["parameter 'theta' listed under 'Returns'"]


def test_checker_reports_a_bad_class():
    problems = check_class(_BadClass)
    assert "no 'Parameters' section" in " ".join(problems["_BadClass"])
    assert problems["_BadClass.method"] == ["no docstring"]
