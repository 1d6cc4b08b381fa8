# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""Declaring node parameters from a frozen dataclass, and validating updates.

Each node describes its parameters once, as a frozen dataclass whose fields carry a default and a
``metadata={'description': ...}``. :func:`declare_config` declares them all (with descriptions
and explicit types, so empty lists work and have a value), :func:`read_config` freezes the
current values into the dataclass for the core, and :func:`guard_updates` refuses an update
that the dataclass's ``validate()`` rejects, with the reason.
"""

import dataclasses
import math
import typing

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter
from rclpy.validate_topic_name import validate_topic_name

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}
_ARRAY_TYPES = {
    str: ParameterType.PARAMETER_STRING_ARRAY,
    float: ParameterType.PARAMETER_DOUBLE_ARRAY,
    int: ParameterType.PARAMETER_INTEGER_ARRAY,
    bool: ParameterType.PARAMETER_BOOL_ARRAY,
}


#: The array types an empty list can arrive as (rclpy infers bytes; ros2cli sends bools).
_EMPTY_ARRAY_KINDS = (Parameter.Type.BYTE_ARRAY, Parameter.Type.BOOL_ARRAY,
                      Parameter.Type.INTEGER_ARRAY, Parameter.Type.DOUBLE_ARRAY,
                      Parameter.Type.STRING_ARRAY)


def param(default, description: str, *, read_only: bool = False):
    """Declare a dataclass field that is also a ROS parameter (tuples become arrays)."""
    meta = {'description': description, 'read_only': read_only}
    if isinstance(default, (list, tuple)):
        return dataclasses.field(default_factory=lambda: tuple(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _param_type(cls, field) -> int:
    hint = typing.get_type_hints(cls)[field.name]
    origin = getattr(hint, '__origin__', None)
    if origin in (tuple, list):
        return _ARRAY_TYPES[hint.__args__[0]]
    return _TYPES[hint]


def _default(field):
    if field.default is not dataclasses.MISSING:
        return field.default
    return list(field.default_factory())


def declare_config(node, cls) -> None:
    """Declare every field of ``cls`` as a parameter of ``node``, each with a value.

    An empty list (a default, or an override ``-p NAME:=[]``) has no type of its own in rclpy
    (it would become a byte array, or stay unset): such a parameter is declared by type, set
    to the empty array of that type, and only then made read-only if it is, so that
    GetParameters (``ros2 param get``, ``dump``) answers a value for it as for every other one.
    An update to an empty list of another array type (``ros2 param load`` of a dump sends
    ``[]`` as a bool array) is taken as the empty array of the declared type.
    """
    arrays = {}
    for field in dataclasses.fields(cls):
        descriptor = ParameterDescriptor(
            name=field.name, type=_param_type(cls, field),
            description=field.metadata.get('description', ''),
            read_only=field.metadata.get('read_only', False))
        default = _default(field)
        if not isinstance(default, list):
            node.declare_parameter(field.name, default, descriptor)
            continue
        kind = Parameter.Type(descriptor.type)
        arrays[field.name] = kind
        writable = ParameterDescriptor(name=descriptor.name, type=descriptor.type,
                                       description=descriptor.description)
        try:
            node.declare_parameter(field.name, default if default else kind, writable)
        except ParameterUninitializedException:
            pass    # an empty-list override of a non-empty default: declared, not set yet
        if node.get_parameter_or(field.name).type_ == Parameter.Type.NOT_SET:
            # Before any on-set callback of the node's: nothing else sees this first value.
            node.set_parameters([Parameter(field.name, kind, [])])
        if descriptor.read_only:
            node.set_descriptor(field.name, descriptor)
    node.add_pre_set_parameters_callback(lambda params: [_retyped_empty(p, arrays)
                                                         for p in params])


def _retyped_empty(param: Parameter, arrays: dict) -> Parameter:
    """``param``, or the declared array type's empty array for an empty array of another."""
    kind = arrays.get(param.name)
    if (kind is None or param.type_ == kind or param.type_ not in _EMPTY_ARRAY_KINDS
            or len(param.value)):
        return param
    return Parameter(param.name, kind, [])


def _coerce(cls, field, value):
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return tuple(value)
    if _param_type(cls, field) == ParameterType.PARAMETER_DOUBLE and isinstance(value, int):
        return float(value)
    return value


def configure(node, cls, setup) -> None:
    """Declare and read ``cls`` on a just-created node, then run ``setup(config)``.

    If anything raises (bad parameters or inputs), the node is destroyed and the error raised
    again: a node must not stay half-built in its context.
    """
    try:
        declare_config(node, cls)
        setup(read_config(node, cls))
    except BaseException:
        node.destroy_node()
        raise


def read_config(node, cls, overrides=None):
    """Freeze the node's current parameter values (plus ``overrides``) into ``cls``."""
    values = {}
    for field in dataclasses.fields(cls):
        current = node.get_parameter_or(field.name)
        if current.type_ == Parameter.Type.NOT_SET:
            # declare_config gives every parameter a value: this one was not declared here.
            value = _default(field)
        else:
            value = current.value
        if overrides and field.name in overrides:
            value = overrides[field.name]
        values[field.name] = _coerce(cls, field, value)
    config = cls(**values)
    if hasattr(config, 'validate'):
        config.validate()
    return config


def guard_updates(node, cls, on_change=None) -> None:
    """Refuse parameter updates that ``cls(...).validate()`` rejects; apply accepted ones.

    ``on_change(config)`` is called with the new frozen config after an accepted update.
    Fields declared ``read_only`` are refused by rclpy itself before this check.
    """

    def check(params: list[Parameter]) -> SetParametersResult:
        overrides = {p.name: p.value for p in params}
        try:
            read_config(node, cls, overrides)
        except (ValueError, TypeError) as exc:
            node.get_logger().warning(f'refused parameter update {sorted(overrides)}: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(check)
    if on_change is not None:
        node.add_post_set_parameters_callback(lambda params: on_change(read_config(node, cls)))


def usage_lines(cls) -> list[str]:
    """Describe each parameter of ``cls`` (name, type, default, description) for ``--help``."""
    names = {v: k for k, v in _TYPES.items()}
    names.update({v: f'{k.__name__}[]' for k, v in _ARRAY_TYPES.items()})
    lines = []
    for field in dataclasses.fields(cls):
        kind = names[_param_type(cls, field)]
        kind = kind if isinstance(kind, str) else kind.__name__
        default = _default(field)
        ro = ', read-only' if field.metadata.get('read_only') else ''
        lines.append(f'  {field.name} ({kind}{ro}, default {default!r}): '
                     f'{field.metadata.get("description", "")}')
    return lines


def agent_names(agents) -> tuple[str, ...]:
    """Return the ``agents`` entries as plain names (``/robot1/`` -> ``robot1``)."""
    return tuple(a.strip('/') for a in agents)


def check_agent_names(agents) -> None:
    """Raise ValueError unless ``agents`` is a non-empty list of unique, valid namespaces."""
    if not agents:
        raise ValueError('agents must not be empty')
    if len(set(agents)) != len(agents):
        raise ValueError(f'agents must be unique, got {list(agents)}')
    for name in agents:
        if not name or not name.strip('/'):
            raise ValueError(f'agent names must not be empty, got {list(agents)}')
        try:
            validate_topic_name(f'{name.rstrip("/")}/odom')
        except Exception as exc:  # rclpy's NameValidationException is not a ValueError
            raise ValueError(f'agent name {name!r} is not a valid namespace: {exc}') from None


def require_positive(name: str, value) -> None:
    """Raise ValueError unless ``value`` is finite and > 0 (for ``validate()`` methods)."""
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f'{name} must be finite and > 0, got {value}')


def require_non_negative(name: str, value) -> None:
    """Raise ValueError unless ``value`` is finite and >= 0 (for ``validate()`` methods)."""
    if not math.isfinite(value) or value < 0:
        raise ValueError(f'{name} must be finite and >= 0, got {value}')


def fleet_param():
    """Declare the ``fleet`` parameter field (every node that reads the fleet has it)."""
    return param('', 'the fleet inline, as YAML: a list of agents {name, pose_source, speed, '
                 'capabilities, x, y} (the /** section of a params file); agents, pose_sources '
                 'and speeds come from it; empty = none', read_only=True)


def fleet_file_param():
    """Declare the ``fleet_file`` parameter field (every node that reads the fleet has it)."""
    return param('', 'a fleet file: a mission file (its agents section) or a file with only '
                 'agents: [{name, pose_source, speed, capabilities, x, y}, ...]; agents, '
                 'pose_sources and speeds come from it; empty = none', read_only=True)
