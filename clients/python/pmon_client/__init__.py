"""pmon_client: a small Python client of the pmon monitor server (pmon.v1.MonitorService).

Installed with pip (`pip install ./clients/python`, stubs generated at install time from the
checkout's protos), or used from a build tree with <build>/clients/python/gen and clients/python
on PYTHONPATH. See clients/python/README.md.
"""
from pmon_client.client import (MonitorClient, batches, read_token, samples_to_batch,
                                secure_channel)
from pmon_client.config import (ConfigError, features_json, fusion_options, parse_message,
                                plugin_config, plugin_options, read_json_config, read_task)
from pmon_client.dataset import (Dataset, DatasetError, columns, iter_examples, read_dataset,
                                 read_header, write_dataset)

__all__ = ["MonitorClient", "secure_channel", "read_token", "batches", "samples_to_batch", "read_dataset", "write_dataset",
           "Dataset", "DatasetError", "columns", "iter_examples", "read_header", "ConfigError",
           "read_task", "parse_message", "read_json_config", "plugin_config", "plugin_options",
           "fusion_options", "features_json"]
