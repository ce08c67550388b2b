"""Typed configuration helpers: task files, pmon's JSON configs, protobuf messages from JSON.

    task = read_task("tasks/l_shape_planar.textproto")      # a pmon.v1.Task
    task.events[0].name, [s.name for s in task.states]
    cfg = read_json_config("eval/configs/sim_default.json")  # the eval/server configuration
    client.load_plugin("hmm", plugin_config_json(cfg, "hmm"))
    client.train_from_file("hmm", path, fusion_config_json=fusion_config_json(cfg), ...)
    msg = parse_message('{"sampleRateHz": 500}', dataset_pb2.DatasetHeader)

A message is read through protobuf's own JSON mapping (google.protobuf.json_format), so a typed
configuration message (proto/pmon/v1/*.proto; its stubs are generated with the others) needs no
key list here; an unknown or mistyped field is a ConfigError naming it.
"""
import json
from typing import Any, Dict, Type, Union

from google.protobuf import json_format, text_format

from pmon.v1 import task_pb2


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


def plugin_config_json(config: Dict[str, Any], plugin: str) -> str:
    """The plugin's own configuration (config["monitors"][plugin]) as LoadPlugin's config_json;
    "{}" (the plugin's defaults) when the configuration does not name the plugin."""
    monitors = config.get("monitors", {})
    if not isinstance(monitors, dict):
        raise ConfigError("monitors = %r. Violated constraint: an object of plugin configurations"
                          % (monitors,))
    return json.dumps(monitors.get(plugin, {}), sort_keys=True)


def fusion_config_json(config: Dict[str, Any]) -> str:
    """config["fusion"] as TrainStart.fusion_config_json ("" = the server's defaults)."""
    fusion = config.get("fusion")
    return "" if fusion is None else json.dumps(fusion, sort_keys=True)


def features_json(config: Dict[str, Any]) -> str:
    """config["features"] as pmon-monitor --features takes it ("" when absent)."""
    features = config.get("features")
    return "" if features is None else json.dumps(features, sort_keys=True)
