"""A learner's node as ``rob1a run --node SPEC``: find it, import it, check it can be built.

``SPEC`` is ``module:ClassName`` (the module imported from the current folder, then
``PYTHONPATH``) or ``path/to/file.py:ClassName`` (the file's folder goes first on
``sys.path``, so its own modules import as they would next to it). Without ``:ClassName``
the module's one :class:`rclpy.node.Node` subclass is taken.

Everything here happens before a run starts, so a node that cannot be imported, a class
that is missing or is no Node, or a constructor that needs arguments is one line naming the
module and what is wrong (:class:`NodeSpecError`, exit code 2 in ``rob1a run``).

The class is constructed as ``ClassName()``: a plain ``def __init__(self):
super().__init__("my_controller")`` works, so do optional arguments and ``**kwargs``
(:mod:`rob1a_bringup.controllers.node_in_process` gives it the run's context and parameters through rclpy's
default context and ``--ros-args``). :func:`find_node_entry` finds the class of a
submission folder by reading the files (without running them), for a grader.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import os
import re
import shlex
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

from rob1a_interfaces.errors import Rob1aError

__all__ = ["NodeCommand", "NodeSpec", "NodeSpecError", "describe_exception", "find_node_entry", "load_node_class", "parse_node_cmd",
           "parse_node_spec"]

_MODULE = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*")
_CLASS = re.compile(r"[A-Za-z_]\w*")


class NodeSpecError(Rob1aError):
    """A ``--node`` or ``--node-cmd`` that cannot be run (import, class, constructor, command)."""


@dataclass(frozen=True)
class NodeSpec:
    """Where a learner's node class lives: a module name, or a file and its folder."""

    text: str                 # as given, for messages
    module: str               # the module name to import
    class_name: str | None    # None: the module's one Node subclass
    folder: Path | None = None  # a file's folder, put first on sys.path

    @property
    def label(self) -> str:
        """``module:Class`` (a file's name for a file), for run folders and summaries."""
        base = f"{self.module}.py" if self.folder is not None else self.module
        return f"{base}:{self.class_name}" if self.class_name else base

    def cli_args(self) -> list[str]:
        """The ``rob1a run`` arguments that run this node (a file as an absolute path)."""
        if self.folder is None:
            return ["--node", self.text]
        return ["--node", f"{self.folder / (self.module + '.py')}" + (f":{self.class_name}" if self.class_name else "")]


@dataclass(frozen=True)
class NodeCommand:
    """A node in its own process (``--node-cmd``): the command's words, ``python`` made this
    Python (the one that has rclpy), as given for messages."""

    text: str
    argv: tuple[str, ...]


def parse_node_spec(text: str) -> NodeSpec:
    """``module:Class``, ``file.py:Class``, ``module`` or ``file.py``; refused in one line otherwise."""
    where, sep, cls = text.rpartition(":") if ":" in text else (text, "", "")
    cls_name = cls if sep else None
    if cls_name is not None and not _CLASS.fullmatch(cls_name):
        raise NodeSpecError(f"--node {text}: {cls_name!r} is not a class name (expected module:ClassName, "
                            "e.g. my_node:MyNode)")
    if where.endswith(".py") or os.sep in where:
        path = Path(where).expanduser()
        if not path.is_file():
            raise NodeSpecError(f"--node {text}: no such file {where}")
        if path.suffix != ".py":
            raise NodeSpecError(f"--node {text}: {where} is not a Python file (expected a .py file)")
        if not _CLASS.fullmatch(path.stem):
            raise NodeSpecError(f"--node {text}: {path.name} cannot be imported as a module (its name must be "
                                "a Python identifier, e.g. my_node.py)")
        return NodeSpec(text, path.stem, cls_name, path.resolve().parent)
    if not _MODULE.fullmatch(where):
        raise NodeSpecError(f"--node {text}: expected module:ClassName (e.g. my_node:MyNode) or "
                            "path/to/my_node.py:MyNode")
    return NodeSpec(text, where, cls_name)


def load_node_class(spec: NodeSpec) -> type:
    """Import the module (current folder and PYTHONPATH; a file's folder first) and return its
    Node class, checked to be constructible as ``Class()``."""
    from rclpy.node import Node

    folder = str(spec.folder) if spec.folder is not None else os.getcwd()
    if folder not in sys.path:
        sys.path.insert(0, folder)
    try:
        module = importlib.import_module(spec.module)
    except ModuleNotFoundError as exc:
        if exc.name and (spec.module == exc.name or spec.module.startswith(exc.name + ".")):
            raise NodeSpecError(f"--node {spec.text}: no module named {spec.module!r} (looked in {folder} and "
                                "PYTHONPATH)") from None
        raise NodeSpecError(f"--node {spec.text}: importing {spec.module} failed: {describe_exception(exc)}") from None
    except Exception as exc:  # the module's own code raised: say where
        raise NodeSpecError(f"--node {spec.text}: importing {spec.module} failed: {describe_exception(exc)}") from None
    if spec.folder is not None:
        expected = (spec.folder / f"{spec.module}.py").resolve()
        found = Path(getattr(module, "__file__", "") or "").resolve()
        if found != expected:
            raise NodeSpecError(f"--node {spec.text}: the module name {spec.module!r} is taken by {found}: "
                                "rename your file")
    classes = [obj for obj in vars(module).values()
               if inspect.isclass(obj) and issubclass(obj, Node) and obj is not Node
               and obj.__module__ == module.__name__]
    if spec.class_name is None:
        if len(classes) != 1:
            found_names = ", ".join(sorted(c.__name__ for c in classes)) or "none"
            raise NodeSpecError(f"--node {spec.text}: name the class (module:ClassName): {spec.module} defines "
                                f"{'no' if not classes else len(classes)} rclpy Node classes ({found_names})")
        cls = classes[0]
    else:
        cls = getattr(module, spec.class_name, None)
        if cls is None:
            names = ", ".join(sorted(c.__name__ for c in classes)) or "none"
            raise NodeSpecError(f"--node {spec.text}: module {spec.module} has no {spec.class_name!r} "
                                f"(its Node classes: {names})")
        if not (inspect.isclass(cls) and issubclass(cls, Node)):
            raise NodeSpecError(f"--node {spec.text}: {spec.module}.{spec.class_name} is not an rclpy Node class "
                                "(class MyNode(rclpy.node.Node))")
    try:
        inspect.signature(cls).bind()
    except TypeError:
        raise NodeSpecError(f"--node {spec.text}: {cls.__name__}{inspect.signature(cls)} needs arguments: rob1a "
                            f"constructs it as {cls.__name__}() (parameters come as ROS parameters: "
                            "-p node.NAME=VALUE)") from None
    except ValueError:  # no signature to read (a C class): try it when the run starts
        pass
    return cls


def parse_node_cmd(text: str) -> NodeCommand:
    """The ``--node-cmd`` words; a leading ``python``/``python3`` becomes this Python."""
    try:
        words = shlex.split(text)
    except ValueError as exc:
        raise NodeSpecError(f"--node-cmd {text!r}: {exc}") from None
    if not words:
        raise NodeSpecError("--node-cmd: empty command (e.g. --node-cmd \"python my_node.py\")")
    if words[0] in ("python", "python3"):
        words[0] = sys.executable
        if len(words) > 1 and words[1].endswith(".py") and not Path(words[1]).is_file():
            raise NodeSpecError(f"--node-cmd {text!r}: no such file {words[1]}")
    return NodeCommand(text, tuple(words))


def find_node_entry(folder: Path, entry: str | None = None) -> NodeSpec:
    """The node of a submission folder, without running its code: ``entry`` (``file.py`` or
    ``file.py:Class``) in ``folder``, or else the one ``.py`` file there that defines a class
    deriving from ``Node``. Raises NodeSpecError naming the folder."""
    folder = Path(folder)
    if entry:
        file, _, cls = entry.partition(":")
        return parse_node_spec(f"{folder / file}" + (f":{cls}" if cls else ""))
    found = []
    for path in sorted(folder.glob("*.py")):
        try:
            tree = ast.parse(path.read_text(errors="replace"))
        except SyntaxError:
            continue
        for item in tree.body:
            if isinstance(item, ast.ClassDef) and any(
                    (isinstance(b, ast.Name) and b.id == "Node") or (isinstance(b, ast.Attribute) and b.attr == "Node")
                    for b in item.bases):
                found.append((path, item.name))
    if len(found) != 1:
        names = ", ".join(f"{p.name}:{c}" for p, c in found) or "none"
        raise NodeSpecError(f"{folder}: expected one rclpy Node class in its .py files, found {names} "
                            "(name it: file.py:ClassName)")
    path, cls = found[0]
    return parse_node_spec(f"{path}:{cls}")


def describe_exception(exc: BaseException) -> str:
    """``Type: message (file, line N)``, the line the innermost frame outside rob1a and importlib."""
    if isinstance(exc, SyntaxError):
        return f"SyntaxError: {exc.msg} ({Path(exc.filename or '?').name}, line {exc.lineno})"
    frames = traceback.extract_tb(exc.__traceback__)
    own = [f for f in frames if "importlib" not in f.filename and f"{os.sep}rob1a_" not in f.filename]
    where = f" ({Path(own[-1].filename).name}, line {own[-1].lineno})" if own else ""
    return f"{type(exc).__name__}: {exc}{where}"
