# SPDX-License-Identifier: Apache-2.0
"""Nodes written in Python (docs/python.md): the base class, the port and parameter declarations,
and the loader the python.node type calls when a graph is validated.

A node class declares its contract as class attributes, read before the graph runs, so `furrow
check` reports a wrong port or parameter at its file:line like for a C++ node:

    class Gain(furrow.Node):
        '''Multiplies a scalar by a gain.'''
        inputs = {"in": furrow.In("Scalar", "value")}
        outputs = {"out": furrow.Out("Scalar", "gain * value")}
        params = {"gain": furrow.Param(2.0, "multiplier", min=-10, max=10)}

        def process(self, stamp, inputs):
            return {"out": furrow.Scalar(self.params.gain * inputs["in"].value)}
"""
import hashlib
import importlib.util
import inspect
import os
import sys
import types

__all__ = ["In", "Out", "Param", "Node"]


class In:
    """An input port: message type name (furrow.MESSAGE_TYPES or "Any"), doc, optional."""

    def __init__(self, type, doc="", optional=False):
        self.type, self.doc, self.optional = type, doc, bool(optional)

    def __repr__(self):
        return f"furrow.In({self.type!r}, {self.doc!r}, optional={self.optional})"


class Out:
    """An output port: message type name and doc."""

    def __init__(self, type, doc=""):
        self.type, self.doc = type, doc

    def __repr__(self):
        return f"furrow.Out({self.type!r}, {self.doc!r})"


_TYPES = {
    "bool": "bool", "int": "int", "double": "double", "float": "double", "string": "string",
    "str": "string", "double_list": "double_list", "int_list": "int_list",
    "string_list": "string_list", bool: "bool", int: "int", float: "double", str: "string",
}


class Param:
    """A parameter: default (its type gives the parameter's type unless `type` says), one-line doc,
    unit, inclusive min/max (numbers, or every element of a list), choices (strings), required
    (no meaningful default), size (exact list length). Types: bool, int, double, string,
    double_list, int_list, string_list."""

    def __init__(self, default=None, doc="", *, type=None, unit="", min=None, max=None,
                 choices=None, required=False, size=None):
        self.default, self.doc, self.unit = default, doc, unit
        self.min, self.max, self.required, self.size = min, max, bool(required), size
        self.choices = list(choices) if choices else []
        self.type = _TYPES.get(type, type) if type is not None else _infer_type(default)

    def __repr__(self):
        return f"furrow.Param({self.default!r}, {self.doc!r}, type={self.type!r})"


def _infer_type(value):
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    if isinstance(value, (list, tuple)) and value:
        if all(isinstance(v, str) for v in value):
            return "string_list"
        if all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return "int_list"
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return "double_list"
    return None


class Node:
    """Base class of a node written in Python.

    Class attributes (read when the graph is validated):
      inputs   {name: furrow.In(type, doc, optional) or a type name}
      outputs  {name: furrow.Out(type, doc) or a type name}
      params   {name: furrow.Param(default, doc, ...) or a default value}
      input_policy  "merge" (default), "sync" or "latest", as for C++ nodes
      source   True for a source (implement produce() instead of process())
      thesis   sections implemented, shown by `furrow nodes`
    The docstring's first line is the summary `furrow nodes` shows, the rest its description.

    An instance is made for each run, with `params` (a namespace of the values in use, by name)
    and `context` (furrow.NodeContext). Then:
      open()                 once, before the first packet
      process(stamp, inputs) inputs: {port: message} for the ports that have a packet in this
                             call; return None or {port: message | (stamp, message) | [those]}
      produce()              sources: return (stamp, {port: message}) or None at the end
      close()                once at the end, also after an error elsewhere
    Messages that arrive are read-only (packets are immutable): make new ones to emit.
    """

    inputs = {}
    outputs = {}
    params = {}
    input_policy = "merge"
    source = False
    thesis = ""

    def __init__(self, params, context):
        self.params = params
        self.context = context

    def open(self):
        pass

    def process(self, stamp, inputs):
        return None

    def produce(self):
        return None

    def close(self):
        pass


def _under(path, folder):
    try:
        return os.path.commonpath([os.path.realpath(path), os.path.realpath(folder)]) == \
            os.path.realpath(folder)
    except ValueError:
        return False


def _python_path():
    return [p for p in os.environ.get("FURROW_PYTHON_PATH", "").split(os.pathsep) if p]


def load_class(module, class_name, graph_dir):
    """The class `class_name` of `module`: a .py file (relative to the working directory if it
    exists there, else to the graph's folder) or a dotted module name on sys.path and
    FURROW_PYTHON_PATH. A file must lie below the graph's folder, the working directory or a
    FURROW_PYTHON_PATH folder: a graph cannot make Furrow run code from anywhere else."""
    for p in reversed(_python_path()):
        if p not in sys.path:
            sys.path.insert(0, p)
    if module.endswith(".py") or os.sep in module:
        path = module
        if not os.path.isabs(path):
            path = path if os.path.exists(path) else os.path.join(graph_dir, path)
        if not os.path.isfile(path):
            raise FileNotFoundError(
                f"Python module file '{module}' not found (relative paths are taken from the "
                f"working directory, then from the graph's folder {graph_dir})")
        path = os.path.realpath(path)
        allowed = [graph_dir, os.getcwd()] + _python_path()
        if not any(_under(path, d) for d in allowed):
            raise PermissionError(
                f"refusing to run '{path}': a graph may name Python files below its own folder, "
                f"the working directory or a folder on FURROW_PYTHON_PATH; add its folder there "
                f"to allow it")
        name = "furrow_user_" + os.path.splitext(os.path.basename(path))[0] + "_" + \
            hashlib.sha1(path.encode()).hexdigest()[:8]
        mod = sys.modules.get(name)
        if mod is None:
            folder = os.path.dirname(path)
            if folder not in sys.path:
                sys.path.append(folder)  # its sibling helper modules import as usual
            spec = importlib.util.spec_from_file_location(name, path)
            mod = importlib.util.module_from_spec(spec)
            sys.modules[name] = mod
            try:
                spec.loader.exec_module(mod)
            except BaseException:
                del sys.modules[name]
                raise
    else:
        mod = importlib.import_module(module)
    cls = getattr(mod, class_name, None)
    if cls is None:
        found = sorted(n for n, v in vars(mod).items()
                       if inspect.isclass(v) and issubclass(v, Node) and v is not Node)
        raise AttributeError(f"module '{module}' has no class '{class_name}' (its node classes: "
                             f"{', '.join(found) if found else 'none'})")
    if not (inspect.isclass(cls) and issubclass(cls, Node)):
        raise TypeError(f"'{class_name}' in '{module}' is not a subclass of furrow.Node")
    return cls


def declaration(cls, message_types):
    """The class's contract as plain data for the C++ side; raises ValueError naming every wrong
    declaration at once."""
    errors = []
    known = set(message_types) | {"Any"}
    where = f"{cls.__module__}.{cls.__qualname__}"

    def ports(attr, kind):
        out = []
        decl = getattr(cls, attr, {}) or {}
        if not isinstance(decl, dict):
            errors.append(f"{attr} must be a dict {{name: furrow.{kind}(type, doc)}}")
            return out
        for name, p in decl.items():
            if isinstance(p, str):
                p = In(p) if kind == "In" else Out(p)
            if not isinstance(p, (In, Out)):
                errors.append(f"{attr}['{name}'] must be furrow.{kind}(type, doc) or a type name")
                continue
            if not isinstance(name, str) or not name.isidentifier():
                errors.append(f"{attr}: port name {name!r} must be an identifier")
                continue
            if p.type not in known:
                errors.append(f"{attr}['{name}']: unknown message type '{p.type}' (known: "
                              f"{', '.join(sorted(known))})")
                continue
            if kind == "Out" and p.type == "Any":
                errors.append(f"outputs['{name}']: an output must have a concrete message type")
                continue
            out.append((name, p.type, p.doc, getattr(p, "optional", False)))
        return out

    inputs = ports("inputs", "In")
    outputs = ports("outputs", "Out")
    params = []
    decl = getattr(cls, "params", {}) or {}
    if not isinstance(decl, dict):
        errors.append("params must be a dict {name: furrow.Param(default, doc)}")
        decl = {}
    for name, p in decl.items():
        if not isinstance(p, Param):
            p = Param(p)
        if name in ("module", "class"):
            errors.append(f"params['{name}']: the name is taken by python.node itself")
            continue
        if p.type not in ("bool", "int", "double", "string", "double_list", "int_list",
                          "string_list"):
            errors.append(f"params['{name}']: cannot tell the type of default {p.default!r}; "
                          f"give type='double' (or bool, int, string, double_list, int_list, "
                          f"string_list)")
            continue
        default = p.default
        if default is None:
            default = {"bool": False, "int": 0, "double": 0.0, "string": ""}.get(p.type, [])
            if not p.required:
                errors.append(f"params['{name}']: give a default or required=True")
                continue
        params.append(dict(name=name, type=p.type, default=default, doc=p.doc, unit=p.unit,
                           min=p.min, max=p.max, choices=p.choices, required=p.required,
                           size=p.size))
    policy = getattr(cls, "input_policy", "merge") or "merge"
    if policy not in ("merge", "sync", "latest"):
        errors.append(f"input_policy must be merge, sync or latest, not {policy!r}")
    source = bool(getattr(cls, "source", False))
    if source and cls.produce is Node.produce:
        errors.append("a source must implement produce()")
    if not source and not inputs:
        errors.append("a node that is not a source needs at least one input")
    if errors:
        raise ValueError(f"class {where}: " + "; ".join(errors))
    doc = inspect.getdoc(cls) or ""
    if cls.__doc__ is None or doc == inspect.getdoc(Node):
        doc = ""
    lines = doc.splitlines()
    summary = lines[0] if lines else f"Python node {cls.__qualname__}"
    description = "\n".join(lines[1:]).strip()
    return dict(summary=summary, description=description, thesis=getattr(cls, "thesis", ""),
                inputs=inputs, outputs=outputs, params=params, input_policy=policy,
                source=source, where=where)


def make_params(**values):
    """The namespace a node instance gets as self.params."""
    return types.SimpleNamespace(**values)
