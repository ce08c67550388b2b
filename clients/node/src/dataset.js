'use strict';
// Reading pmon dataset files (.pmds), docs/dataset-format.md: 8 bytes magic "PMONDS01", a
// varint-length-delimited pmon.v1.DatasetHeader (format "pmon.dataset.v1", version 1), then
// varint-length-delimited pmon.v1.EventExample messages to the end of the file. Every example is
// checked as the C++ reader checks it (framework/src/dataset.cc); a DatasetError names the example
// index and the field. Messages are plain objects with the .proto's field names (snake_case);
// stamps (stamp_ns) and every other 64-bit integer are BigInt.
//
//   const { header, examples } = readDataset('train.pmds');
//   for (const ex of iterExamples('train.pmds')) console.log(ex.event, ex.samples.stamp_ns[0]);
const fs = require('node:fs');
const protobuf = require('protobufjs');
const { reflectionRoot } = require('./protos');
const { withBigInts } = require('./int64');

const MAGIC = 'PMONDS01';
const FORMAT = 'pmon.dataset.v1';
const VERSION = 1;
const WRENCH = ['fx', 'fy', 'fz', 'tx', 'ty', 'tz'];
const MOTION = ['x', 'y', 'theta', 'vx', 'vy', 'wz'];
const TO_OBJECT = { longs: String, enums: String, defaults: true, arrays: true, objects: true };

class DatasetError extends Error {}

function validateBatch(b) {
  const n = b.stamp_ns.length;
  for (const name of [...WRENCH, ...MOTION]) {
    const m = b[name].length;
    if ((m || WRENCH.includes(name)) && m !== n) {
      throw new DatasetError(`batch.${name} has ${m} values for ${n} stamps`);
    }
  }
  for (let i = 1; i < n; i++) {
    if (b.stamp_ns[i] <= b.stamp_ns[i - 1]) {
      throw new DatasetError(`sample ${i}: stamp_ns = ${b.stamp_ns[i]}. Violated constraint: ` +
        `stamps strictly increase (previous ${b.stamp_ns[i - 1]})`);
    }
  }
  for (const name of [...WRENCH, ...MOTION]) {
    const col = b[name];
    if (!col.length || col.every(Number.isNaN)) continue; // a missing axis: NaN throughout
    const i = col.findIndex((v) => !Number.isFinite(v));
    if (i >= 0) {
      throw new DatasetError(`sample ${i}: ${name} = ${col[i]}. Violated constraint: finite ` +
        '(a missing axis is NaN for the whole batch)');
    }
  }
}

function validateExample(ex, header) {
  if (!header.event_names.includes(ex.event)) {
    throw new DatasetError(`event = '${ex.event}'. Violated constraint: one of the header's ` +
      'event_names');
  }
  validateBatch(ex.samples);
  const n = ex.samples.stamp_ns.length;
  if (!(ex.onset_index >= 0 && ex.onset_index < Math.max(n, 1))) {
    throw new DatasetError(`onset_index = ${ex.onset_index}. Violated constraint: ` +
      `0 <= onset_index < samples (${n})`);
  }
  if (!(ex.motion_start_index >= 0 && ex.motion_start_index <= ex.onset_index)) {
    throw new DatasetError(`motion_start_index = ${ex.motion_start_index}. Violated constraint: ` +
      `0 <= motion_start_index <= onset_index (${ex.onset_index})`);
  }
}

function types() {
  const root = reflectionRoot();
  return {
    Header: root.lookupType('pmon.v1.DatasetHeader'),
    Example: root.lookupType('pmon.v1.EventExample'),
  };
}

function decodeNext(type, reader, where) {
  try {
    const msg = type.decodeDelimited(reader);
    return withBigInts(type, type.toObject(msg, TO_OBJECT));
  } catch (e) {
    throw new DatasetError(`${where}: truncated or corrupt (${e.message})`);
  }
}

// Yields { header } first, then each example (validated unless validate is false).
function* records(path, validate) {
  const data = fs.readFileSync(path);
  if (data.subarray(0, 8).toString('latin1') !== MAGIC) {
    throw new DatasetError(`${path} is not a pmon dataset (magic ` +
      `${JSON.stringify(data.subarray(0, 8).toString('latin1'))})`);
  }
  const { Header, Example } = types();
  const reader = protobuf.Reader.create(data.subarray(8));
  const header = decodeNext(Header, reader, `${path}: header`);
  if (header.format !== FORMAT) {
    throw new DatasetError(`${path}: header.format = '${header.format}', expected '${FORMAT}'`);
  }
  if (header.version !== VERSION) {
    throw new DatasetError(`${path}: dataset version ${header.version} not supported ` +
      `(this reader: ${VERSION})`);
  }
  yield { header };
  for (let i = 0; reader.pos < reader.len; i++) {
    const ex = decodeNext(Example, reader, `${path}: example ${i}`);
    if (validate) {
      try {
        validateExample(ex, header);
      } catch (e) {
        throw new DatasetError(`${path}: example ${i}: ${e.message}`);
      }
    }
    yield ex;
  }
}

function* iterExamples(path, { validate = true } = {}) {
  const it = records(path, validate);
  it.next();
  yield* it;
}

function readDataset(path, { validate = true } = {}) {
  const it = records(path, validate);
  const { header } = it.next().value;
  return { header, examples: [...it] };
}

// Examples per event in the header's vocabulary order (as `pmon dataset info`).
function perEvent({ header, examples }) {
  const counts = Object.fromEntries(header.event_names.map((n) => [n, 0]));
  for (const ex of examples) counts[ex.event] += 1;
  return counts;
}

module.exports = {
  readDataset, iterExamples, perEvent, validateExample, validateBatch, DatasetError,
  MAGIC, FORMAT, VERSION, WRENCH, MOTION,
};
