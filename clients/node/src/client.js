'use strict';
// MonitorClient: the pmon.v1.MonitorService calls over @grpc/grpc-js, each with a deadline, as
// promises (unary, Train) and async iterables (Monitor). Messages are plain objects with the
// .proto's field names; 64-bit integers (stamps, counters) are BigInt both ways (src/int64.js).
//
//   const c = new MonitorClient('127.0.0.1:50051');   // TLS + token: { rootCa, token } (security.js)
//   await c.waitReady();
//   const { available } = await c.listPlugins();
//   await c.loadPlugin('hmm', { covariance: 'floor', covariance_floor: 0.1 });   // its options
//   const progress = await c.trainFromFile('hmm', '/data/train.pmds');   // a file on the server
//   for await (const r of c.monitor(requests())) if (r.verdict) console.log(r.verdict.event);
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');
const { protoRoots, protoFiles, reflectionRoot } = require('./protos');
const { withBigInts, forWire } = require('./int64');
const { WRENCH, MOTION } = require('./dataset');
const { secureChannel } = require('./security');

const LOADER = { keepCase: true, longs: String, enums: String, defaults: true, oneofs: true };

let cachedPackage = null;
function grpcPackage() {
  if (!cachedPackage) {
    const roots = protoRoots();
    const def = protoLoader.loadSync(protoFiles(roots), { ...LOADER, includeDirs: roots.includeDirs });
    cachedPackage = grpc.loadPackageDefinition(def);
  }
  return cachedPackage;
}

const type = (name) => reflectionRoot().lookupType(name);
const outbound = (name, obj) => forWire(type(name), structuredClone(obj));
const inbound = (name, obj) => withBigInts(type(name), obj);

// google.protobuf.Struct (a plugin's options: LoadPluginRequest.config, PluginStatus.config) from
// and to a plain JSON object, so that a caller never sees the Struct's wire form. protobufjs
// bundles the well-known types with lowerCamelCase field names (numberValue …) despite keepCase.
function toValue(v) {
  if (v === null || v === undefined) return { nullValue: 'NULL_VALUE' };
  if (typeof v === 'number') return { numberValue: v };
  if (typeof v === 'string') return { stringValue: v };
  if (typeof v === 'boolean') return { boolValue: v };
  if (Array.isArray(v)) return { listValue: { values: v.map(toValue) } };
  if (typeof v === 'object') return { structValue: toStruct(v) };
  throw new TypeError(`plugin options: ${typeof v} is not a JSON value`);
}

function toStruct(obj = {}) {
  if (obj === null || typeof obj !== 'object' || Array.isArray(obj)) {
    throw new TypeError('plugin options: a JSON object, e.g. { states: 4 }');
  }
  return { fields: Object.fromEntries(Object.entries(obj).map(([k, v]) => [k, toValue(v)])) };
}

function fromValue(v) {
  switch (v.kind) {
    case 'numberValue': return v.numberValue;
    case 'stringValue': return v.stringValue;
    case 'boolValue': return v.boolValue;
    case 'structValue': return fromStruct(v.structValue);
    case 'listValue': return (v.listValue.values || []).map(fromValue);
    default: return null;
  }
}

function fromStruct(s) {
  const fields = (s && s.fields) || {};
  return Object.fromEntries(Object.entries(fields).map(([k, v]) => [k, fromValue(v)]));
}

// A PluginStatus with its `config` as a plain object.
const plainStatus = (st) => ({ ...st, config: fromStruct(st.config) });

// The samples [start, stop) of a SensorBatch object, present columns only.
function samplesToBatch(batch, start, stop) {
  const out = { frame_id: batch.frame_id || '', stamp_ns: batch.stamp_ns.slice(start, stop) };
  for (const name of [...WRENCH, ...MOTION]) {
    if (batch[name] && batch[name].length) out[name] = batch[name].slice(start, stop);
  }
  return out;
}

// Consecutive batches of at most `size` samples.
function* batches(batch, size) {
  const n = batch.stamp_ns.length;
  for (let i = 0; i < n; i += size) yield samplesToBatch(batch, i, Math.min(n, i + size));
}

class MonitorClient {
  // `deadlineMs`: the deadline of every unary call. Plaintext by default; with `rootCa` TLS, the
  // bearer `token` on every call, `clientCert`/`clientKey` for mutual TLS and `serverName` to
  // verify another name than the address's host (security.js secureChannel). A token without
  // rootCa is refused: it would cross in clear.
  constructor(address, { deadlineMs = 20000, rootCa = null, token = null, clientCert = null,
    clientKey = null, serverName = null } = {}) {
    const pkg = grpcPackage();
    this.address = address;
    this.deadlineMs = deadlineMs;
    if (rootCa !== null) {
      this.channel = secureChannel(address, rootCa, { token, clientCert, clientKey, serverName });
    } else if (token || clientCert || clientKey) {
      throw new TypeError('a token or client certificate needs TLS: give rootCa (the server\'s CA)');
    } else {
      this.channel = new grpc.Channel(address, grpc.credentials.createInsecure(), {});
    }
    // Both stubs share the one channel.
    this.stub = new pkg.pmon.v1.MonitorService(address, null, { channelOverride: this.channel });
    this.health = new pkg.grpc.health.v1.Health(address, null, { channelOverride: this.channel });
  }

  close() {
    this.channel.close();
  }

  deadline(ms = this.deadlineMs) {
    return new Date(Date.now() + ms);
  }

  waitReady(timeoutMs = 10000) {
    return new Promise((resolve, reject) => {
      this.stub.waitForReady(this.deadline(timeoutMs), (err) => (err ? reject(err) : resolve()));
    });
  }

  unary(stub, method, requestType, request, responseType) {
    return new Promise((resolve, reject) => {
      stub[method](outbound(requestType, request), { deadline: this.deadline() }, (err, r) => {
        if (err) reject(err);
        else resolve(inbound(responseType, r));
      });
    });
  }

  async serving(service = '') {
    const r = await this.unary(this.health, 'Check', 'grpc.health.v1.HealthCheckRequest',
      { service }, 'grpc.health.v1.HealthCheckResponse');
    return r.status === 'SERVING';
  }

  async listPlugins() {
    const r = await this.unary(this.stub, 'ListPlugins', 'pmon.v1.ListPluginsRequest', {},
      'pmon.v1.ListPluginsResponse');
    return { ...r, loaded: r.loaded.map(plainStatus) };
  }

  // `config`: the plugin's own options, a plain object ({} = its defaults). The plugin checks it
  // against its options message: a bad key or value is INVALID_ARGUMENT naming the field.
  async loadPlugin(name, config = {}) {
    return plainStatus(await this.unary(this.stub, 'LoadPlugin', 'pmon.v1.LoadPluginRequest',
      { name, config: toStruct(config) }, 'pmon.v1.PluginStatus'));
  }

  // Calibrate: `options` are pmon.v1.FusionOptions ({ tau: 0.8, order: [...] }, config.proto).
  calibrate(policy, { datasetPath = '', options = null, saveModel = false,
    timeoutMs = 300000 } = {}) {
    const req = { policy, dataset_path: datasetPath, save_model: saveModel };
    if (options) req.options = options;
    return new Promise((resolve, reject) => {
      this.stub.Calibrate(outbound('pmon.v1.CalibrateRequest', req),
        { deadline: this.deadline(timeoutMs) }, (err, r) => {
          if (err) reject(err);
          else resolve(inbound('pmon.v1.CalibrateResponse', r));
        });
    });
  }

  recognize(state, window, onsetIndex = 0) {
    return this.unary(this.stub, 'Recognize', 'pmon.v1.RecognizeRequest',
      { state, window, onset_index: onsetIndex }, 'pmon.v1.Verdict');
  }

  async stats() {
    const s = await this.unary(this.stub, 'GetStats', 'pmon.v1.GetStatsRequest', {},
      'pmon.v1.Stats');
    return { ...s, plugins: s.plugins.map(plainStatus) };
  }

  // Train: `start` is a TrainStart ({plugin, dataset_path, save_model}); `examples` (EventExample
  // objects, e.g. from readDataset) are streamed after it. Resolves to the TrainProgress messages.
  async train(start, examples = [], { timeoutMs = 300000 } = {}) {
    const call = this.stub.Train({ deadline: this.deadline(timeoutMs) });
    const progress = [];
    const done = (async () => {
      for await (const p of call) progress.push(inbound('pmon.v1.TrainProgress', p));
    })();
    await writeAll(call, (function* () {
      yield outbound('pmon.v1.TrainRequest', { start });
      for (const example of examples) yield outbound('pmon.v1.TrainRequest', { example });
    })());
    await done;
    return progress;
  }

  trainFromFile(plugin, datasetPath, options = {}) {
    return this.train({ plugin, dataset_path: datasetPath, ...options });
  }

  // The Monitor stream: `requests` (an iterable or async iterable of MonitorRequest objects,
  // {batch}, {state: {state}} or {motion: {primitive}}) is written with back-pressure; the returned async iterable
  // yields MonitorResponse objects ({event} or {verdict}).
  async* monitor(requests, { timeoutMs = 600000 } = {}) {
    const call = this.stub.Monitor({ deadline: this.deadline(timeoutMs) });
    let writeError = null;
    const writing = writeAll(call, (async function* () {
      for await (const r of requests) yield outbound('pmon.v1.MonitorRequest', r);
    })()).catch((e) => { writeError = e; call.cancel(); });
    for await (const r of call) yield inbound('pmon.v1.MonitorResponse', r);
    await writing;
    if (writeError) throw writeError;
  }

  static batchRequest(batch) {
    return { batch };
  }

  static stateRequest(state) {
    return { state: { state } };
  }

  // A commanded motion starts with the next batch (the server detector's motion_blank_s).
  static motionRequest(primitive = '') {
    return { motion: { primitive } };
  }
}

// Writes every message of an (async) iterable, waiting for 'drain' when the stream is full, then
// half-closes.
async function writeAll(call, messages) {
  for await (const m of messages) {
    if (!call.write(m)) await new Promise((resolve) => call.once('drain', resolve));
  }
  call.end();
}

module.exports = { MonitorClient, batches, samplesToBatch, toStruct, fromStruct };
