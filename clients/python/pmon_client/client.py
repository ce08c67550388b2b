"""MonitorClient: the pmon.v1.MonitorService calls, each with a deadline, and helpers that cut a
recorded stream into sensor batches (columns, not one message per sample)."""

import grpc

import health_pb2
import health_pb2_grpc
from pmon.v1 import config_pb2, monitor_pb2, monitor_pb2_grpc, signal_pb2
from pmon_client.config import parse_message, plugin_options

WRENCH = ("fx", "fy", "fz", "tx", "ty", "tz")
MOTION = ("x", "y", "theta", "vx", "vy", "wz")


def samples_to_batch(batch, start, stop):
    """A SensorBatch holding samples [start, stop) of `batch` (a SensorBatch)."""
    out = signal_pb2.SensorBatch(frame_id=batch.frame_id)
    out.stamp_ns.extend(batch.stamp_ns[start:stop])
    for name in WRENCH + MOTION:
        col = getattr(batch, name)
        if len(col):
            getattr(out, name).extend(col[start:stop])
    return out


def batches(batch, size):
    """Cuts one SensorBatch into consecutive batches of at most `size` samples."""
    n = len(batch.stamp_ns)
    for i in range(0, n, size):
        yield samples_to_batch(batch, i, min(n, i + size))


def _pem(value):
    """PEM bytes from bytes, a str of PEM text, or a path."""
    if value is None or isinstance(value, bytes):
        return value
    if value.lstrip().startswith("-----BEGIN"):
        return value.encode()
    with open(value, "rb") as f:
        return f.read()


def secure_channel(address, root_ca, token=None, client_cert=None, client_key=None,
                   server_name=None, options=None):
    """A channel to a pmon server with TLS (docs/security.md): the server's certificate verified
    against `root_ca` (PEM bytes, PEM text or a file path), `token` sent on every call as
    "authorization: Bearer TOKEN" (gRPC's access-token credentials, never over plaintext), and
    `client_cert`/`client_key` for a server that requires client certificates (--tls-client-ca).
    `server_name` overrides the name verified in the certificate (default: the address's host)."""
    creds = grpc.ssl_channel_credentials(root_certificates=_pem(root_ca),
                                         private_key=_pem(client_key),
                                         certificate_chain=_pem(client_cert))
    if token:
        creds = grpc.composite_channel_credentials(creds, grpc.access_token_call_credentials(token))
    opts = list(options or [])
    if server_name:
        opts.append(("grpc.ssl_target_name_override", server_name))
    return grpc.secure_channel(address, creds, opts)


def read_token(path):
    """The bearer token of a token file (its first line, as pmon-dec's --*-token-file)."""
    with open(path) as f:
        token = f.readline().strip()
    if not token:
        raise ValueError("%s: the first line must be the token" % path)
    return token


class MonitorClient:
    """A connection to a pmon-monitor server. `timeout` (s) is the deadline of every unary call.
    Plaintext by default; with `root_ca` TLS and the `token` (see secure_channel)."""

    def __init__(self, address, timeout=20.0, root_ca=None, token=None, client_cert=None,
                 client_key=None, server_name=None):
        self.address = address
        self.timeout = timeout
        if root_ca is not None:
            self.channel = secure_channel(address, root_ca, token, client_cert, client_key,
                                          server_name)
        elif token:
            raise ValueError("a token needs TLS: give root_ca (the server's CA)")
        else:
            self.channel = grpc.insecure_channel(address)
        self.stub = monitor_pb2_grpc.MonitorServiceStub(self.channel)
        self.health = health_pb2_grpc.HealthStub(self.channel)

    def close(self):
        self.channel.close()

    def wait_ready(self, timeout=10.0):
        grpc.channel_ready_future(self.channel).result(timeout=timeout)

    def serving(self, service=""):
        r = self.health.Check(health_pb2.HealthCheckRequest(service=service), timeout=self.timeout)
        return r.status == health_pb2.HealthCheckResponse.SERVING

    def list_plugins(self):
        return self.stub.ListPlugins(monitor_pb2.ListPluginsRequest(), timeout=self.timeout)

    def load_plugin(self, name, config=None):
        """LoadPlugin. `config`: the plugin's options, a dict, JSON text or a Struct (None: its
        defaults); a bad key or value is the server's INVALID_ARGUMENT naming the field."""
        return self.stub.LoadPlugin(
            monitor_pb2.LoadPluginRequest(name=name, config=plugin_options(config)),
            timeout=self.timeout)

    def unload_plugin(self, name):
        self.stub.UnloadPlugin(monitor_pb2.UnloadPluginRequest(name=name), timeout=self.timeout)

    def train_from_file(self, plugin, dataset_path, save_model=False, timeout=300.0):
        """Trains on a dataset file on the server; returns the progress messages. The last one's
        `fusion` says which fusion is in effect (training never recalibrates: see calibrate)."""
        start = monitor_pb2.TrainStart(plugin=plugin, dataset_path=dataset_path,
                                       save_model=save_model)
        reqs = iter([monitor_pb2.TrainRequest(start=start)])
        return list(self.stub.Train(reqs, timeout=timeout))

    def calibrate(self, policy="", dataset_path="", options=None, save_model=False,
                  timeout=300.0):
        """The Calibrate RPC. With dataset_path (a .pmds file on the server, another recording
        than the training set) the server calibrates the fusion of all loaded, trained plugins on
        it and switches to `policy` ("" = "controller"); without it, it switches the policy on
        the installed calibration ("product" returns to the plain product rule). Returns the
        CalibrateResponse: `fusion` describes the fusion now in effect (docs/monitor.md).
        `options`: fusion options, a pmon.v1.FusionOptions or a dict ({"tau": 0.8, ...}; an
        unknown key is a ConfigError naming it); None keeps the server's defaults."""
        req = monitor_pb2.CalibrateRequest(dataset_path=dataset_path, policy=policy,
                                           save_model=save_model)
        if options is not None:
            if not isinstance(options, config_pb2.FusionOptions):
                options = parse_message(options, config_pb2.FusionOptions, "options")
            req.options.CopyFrom(options)
        return self.stub.Calibrate(req, timeout=timeout)

    def train_examples(self, plugin, examples, save_model=False, timeout=300.0):
        """Streams EventExample messages to the server and trains on them."""
        def reqs():
            yield monitor_pb2.TrainRequest(
                start=monitor_pb2.TrainStart(plugin=plugin, save_model=save_model))
            for ex in examples:
                yield monitor_pb2.TrainRequest(example=ex)
        return list(self.stub.Train(reqs(), timeout=timeout))

    def get_model(self, plugin):
        return self.stub.GetModel(monitor_pb2.GetModelRequest(plugin=plugin),
                                  timeout=self.timeout).model

    def put_model(self, plugin, model, save_model=False):
        return self.stub.PutModel(
            monitor_pb2.PutModelRequest(plugin=plugin, model=model, save_model=save_model),
            timeout=self.timeout)

    def recognize(self, state, window, onset_index=0):
        return self.stub.Recognize(
            monitor_pb2.RecognizeRequest(state=state, window=window, onset_index=onset_index),
            timeout=self.timeout)

    def stats(self):
        return self.stub.GetStats(monitor_pb2.GetStatsRequest(), timeout=self.timeout)

    def monitor(self, requests, timeout=600.0):
        """Opens a Monitor stream. `requests` yields MonitorRequest messages (use batch_request /
        state_request / motion_request); returns the iterator of MonitorResponse messages."""
        return self.stub.Monitor(requests, timeout=timeout)

    @staticmethod
    def batch_request(batch):
        return monitor_pb2.MonitorRequest(batch=batch)

    @staticmethod
    def state_request(state):
        return monitor_pb2.MonitorRequest(state=monitor_pb2.ContactStateUpdate(state=state))

    @staticmethod
    def motion_request(primitive=""):
        """A commanded motion starts with the next batch (the detector's motion_blank_s)."""
        return monitor_pb2.MonitorRequest(motion=monitor_pb2.MotionStart(primitive=primitive))
