'use strict';
// Reading pmon dataset files (.pmds), docs/dataset-format.md: 8 bytes magic "PMONDS02", then
// records to the end of the file — record 0 a pmon.v1.DatasetHeader (format "pmon.dataset.v1",
// version 1), every later one a pmon.v1.EventExample. A record is a varint length n, n bytes of the
// message and 4 bytes (little-endian) of the CRC-32 of the varint and the n bytes. Files of the
// first framing (magic "PMONDS01": the same records without checksums) are still read; they carry
// no checksum. Every record's checksum and every example are checked as the C++ reader checks them
// (framework/engine/src/dataset.cc): a DatasetError names the entry, the record and its byte offset
// for a damaged file ("example 2: checksum mismatch (stored 0x…, computed 0x…) (record 3 at byte
// 1187)"), the example index and the field for an invalid example. Messages are plain objects
// with the .proto's field names (snake_case); stamps (stamp_ns) and every other 64-bit integer
// are BigInt.
//
//   const { header, examples } = readDataset('train.pmds');
//   for (const ex of iterExamples('train.pmds')) console.log(ex.event, ex.samples.stamp_ns[0]);
const fs = require('node:fs');
const zlib = require('node:zlib');
const { reflectionRoot } = require('./protos');
const { withBigInts } = require('./int64');

const MAGIC = 'PMONDS02'; // every record checksummed
const MAGIC_V1 = 'PMONDS01'; // no checksums
const FORMAT = 'pmon.dataset.v1';
const VERSION = 1;
const WRENCH = ['fx', 'fy', 'fz', 'tx', 'ty', 'tz'];
const MOTION = ['x', 'y', 'theta', 'vx', 'vy', 'wz'];
const TO_OBJECT = { longs: String, enums: String, defaults: true, arrays: true, objects: true };

class DatasetError extends Error {}

// CRC-32/IEEE as zlib computes it (the C++ writer's, Python's zlib.crc32). zlib.crc32 is new in
// Node 20.15 and 22.2; Debian 12's Node 18 (package.json allows >= 18) has none, so this table
// version stands in for it there.
let crcTable = null;
function crc32Table(bytes, crc = 0) {
  if (!crcTable) {
    crcTable = new Uint32Array(256);
    for (let n = 0; n < 256; n++) {
      let c = n;
      for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
      crcTable[n] = c >>> 0;
    }
  }
  let c = ~crc >>> 0;
  for (let i = 0; i < bytes.length; i++) c = crcTable[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
  return ~c >>> 0;
}
const crc32 = typeof zlib.crc32 === 'function' ? (b, c = 0) => zlib.crc32(b, c) : crc32Table;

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

// The records after the magic; `next(what, mayEnd)` returns a record's message bytes, or null
// when the file ends exactly before it and `mayEnd`.
function recordReader(data, path, checksummed) {
  let pos = 8;
  let index = 0;
  let last = { index: 0, at: 8 };
  const loss = (what, at, i, problem) =>
    new DatasetError(`${path}: ${what}: ${problem} (record ${i} at byte ${at})`);
  return {
    next(what, mayEnd) {
      const at = pos;
      const fail = (problem) => loss(what, at, index, problem);
      if (pos >= data.length) {
        if (mayEnd) return null;
        throw fail('truncated (the file ends before it)');
      }
      let n = 0n;
      let p = pos;
      for (let shift = 0n; ; shift += 7n) {
        if (p >= data.length) throw fail('truncated (in its length prefix)');
        const c = data[p++];
        if (shift > 63n) throw fail('corrupt (a length prefix longer than 10 bytes)');
        n |= BigInt(c & 0x7f) << shift;
        if (!(c & 0x80)) break;
      }
      if (n > 0x7fffffffn) throw fail(`corrupt (length ${n} bytes, beyond protobuf's 2 GiB)`);
      const len = Number(n);
      const end = p + len;
      if (end > data.length) {
        throw fail(`truncated (${data.length - p} of ${len} message bytes)`);
      }
      if (checksummed) {
        if (end + 4 > data.length) {
          throw fail(`truncated (${data.length - end} of the 4 bytes of its checksum)`);
        }
        const stored = data.readUInt32LE(end);
        const computed = crc32(data.subarray(pos, end));
        if (stored !== computed) {
          const hex = (v) => `0x${v.toString(16).padStart(8, '0')}`;
          throw fail(`checksum mismatch (stored ${hex(stored)}, computed ${hex(computed)})`);
        }
      }
      last = { index, at };
      index += 1;
      pos = end + (checksummed ? 4 : 0);
      return data.subarray(p, end);
    },
    // The message of the bytes `next` returned last.
    decode(type, bytes, what) {
      let msg;
      try {
        msg = type.decode(bytes);
      } catch (e) {
        throw loss(what, last.at, last.index, `corrupt (not a ${type.fullName.slice(1)})`);
      }
      return withBigInts(type, type.toObject(msg, TO_OBJECT));
    },
  };
}

// Yields { header } first, then each example (validated unless validate is false).
function* records(path, validate) {
  const data = fs.readFileSync(path);
  const magic = data.subarray(0, 8).toString('latin1');
  if (magic !== MAGIC && magic !== MAGIC_V1) {
    throw new DatasetError(`${path} is not a pmon dataset (magic ${JSON.stringify(magic)})`);
  }
  const { Header, Example } = types();
  const reader = recordReader(data, path, magic === MAGIC);
  const header = reader.decode(Header, reader.next('header', false), 'header');
  if (header.format !== FORMAT) {
    throw new DatasetError(`${path}: header.format = '${header.format}', expected '${FORMAT}'`);
  }
  if (header.version !== VERSION) {
    throw new DatasetError(`${path}: dataset version ${header.version} not supported ` +
      `(this reader: ${VERSION})`);
  }
  yield { header };
  for (let i = 0; ; i++) {
    const what = `example ${i}`;
    const bytes = reader.next(what, true);
    if (bytes === null) return;
    const ex = reader.decode(Example, bytes, what);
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
  readDataset, iterExamples, perEvent, validateExample, validateBatch, DatasetError, crc32,
  crc32Table, MAGIC, MAGIC_V1, FORMAT, VERSION, WRENCH, MOTION,
};
