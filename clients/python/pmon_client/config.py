"""Typed configuration helpers: task files, pmon's JSON configs, protobuf messages from JSON.

    task = read_task("tasks/l_shape_planar.textproto")      # a pmon.v1.Task
    task.events[0].name, [s.name for s in task.states]
    cfg = read_json_config("eval/configs/sim_default.json")  # the eval/server configuration
    client.load_plugin("hmm", plugin_config(cfg, "hmm"))       # a google.protobuf.Struct
    client.calibrate("controller", dataset_path=cal, options=fusion_options(cfg))
    msg = parse_message('{"sampleRateHz": 500}', dataset_pb2.DatasetHeader)

A message is read through protobuf's own JSON mapping (google.protobuf.json_format), so a typed
configuration message (proto/pmon/v1/*.proto; its stubs are generated with the others) needs no
key list here; an unknown or mistyped field is a ConfigError naming it.
"""
import json
from typing import Any, Dict, Type, Union

from google.protobuf import json_format, struct_pb2, text_format

from pmon.v1 import config_pb2, task_pb2


class ConfigError(ValueError):
    """A configuration that cannot be read, naming the file and the field."""


def read_task(path: str) -> "task_pb2.Task":
    """The task file the servers read (--task), as a pmon.v1.Task."""
    with open(path) as f:
        text = f.read()
    try:
        return text_format.Parse(text, task_pb2.Task())
    except text_format.ParseError as e:
        raise ConfigError("%s: %s" % (path, e)) from None


def parse_message(config: Union[str, Dict[str, Any]], message_type: Type, where: str = "config"):
    """A protobuf message of `message_type` from JSON text or a dict (proto3 JSON mapping: field
    names in lowerCamelCase or as written in the .proto)."""
    try:
        if isinstance(config, str):
            return json_format.Parse(config, message_type())
        return json_format.ParseDict(config, message_type())
    except json_format.ParseError as e:
        raise ConfigError("%s: %s" % (where, e)) from None


def read_json_config(path: str) -> Dict[str, Any]:
    """A JSON configuration file (eval/configs/*.json, pmon-monitor --config) as a dict."""
    try:
        with open(path) as f:
            cfg = json.load(f)
    except json.JSONDecodeError as e:
        raise ConfigError("%s: line %d column %d: %s" % (path, e.lineno, e.colno, e.msg)) from None
    if not isinstance(cfg, dict):
        raise ConfigError("%s: the top level is %s, expected an object" % (path, type(cfg).__name__))
    return cfg


def plugin_options(options: Union[None, str, Dict[str, Any], "struct_pb2.Struct"],
                   where: str = "config") -> "struct_pb2.Struct":
    """A plugin's options as LoadPluginRequest.config takes them (a google.protobuf.Struct) from a
    dict, JSON text or a Struct; None is the plugin's defaults. The plugin checks the keys against
    its own options message (the server answers INVALID_ARGUMENT naming the field)."""
    if isinstance(options, struct_pb2.Struct):
        return options
    if options is None:
        return struct_pb2.Struct()
    if isinstance(options, str):
        try:
            options = json.loads(options) if options.strip() else {}
        except json.JSONDecodeError as e:
            raise ConfigError("%s: not JSON: %s" % (where, e)) from None
    if not isinstance(options, dict):
        raise ConfigError("%s = %r. Violated constraint: a JSON object" % (where, options))
    s = struct_pb2.Struct()
    s.update(options)
    return s


def plugin_config(config: Dict[str, Any], plugin: str) -> "struct_pb2.Struct":
    """The plugin's own options in an evaluation config (config["monitors"][plugin]) as
    LoadPluginRequest.config; empty (the plugin's defaults) when the config does not name it."""
    monitors = config.get("monitors", {})
    if not isinstance(monitors, dict):
        raise ConfigError("monitors = %r. Violated constraint: an object of plugin configurations"
                          % (monitors,))
    return plugin_options(monitors.get(plugin, {}), "monitors.%s" % plugin)


def fusion_options(config: Dict[str, Any]) -> "config_pb2.FusionOptions":
    """config["fusion"] as CalibrateRequest.options (pmon.v1.FusionOptions); None when the config
    has none (the server's defaults). An unknown or mistyped key is a ConfigError naming it."""
    fusion = config.get("fusion")
    return None if fusion is None else parse_message(fusion, config_pb2.FusionOptions, "fusion")


def features_json(config: Dict[str, Any]) -> str:
    """config["features"] as pmon-monitor --features takes it ("" when absent)."""
    features = config.get("features")
    return "" if features is None else json.dumps(features, sort_keys=True)
