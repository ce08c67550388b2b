'use strict';
// 64-bit integers (stamps in ns, counters) are BigInt in everything this client returns and
// accepts BigInt, number or decimal string on the way in. On the wire gRPC's loader carries them
// as decimal strings (proto-loader `longs: String`); these walks convert at the boundary, driven
// by the protobufjs reflection of the message type, so no field is listed by hand.
const INT64 = new Set(['int64', 'uint64', 'sint64', 'fixed64', 'sfixed64']);

function convertMessage(type, obj, leaf) {
  if (obj === null || obj === undefined) return obj;
  for (const field of type.fieldsArray) {
    const name = field.name;
    if (!(name in obj) || obj[name] === null || obj[name] === undefined) continue;
    const rt = field.resolvedType;
    const one = INT64.has(field.type)
      ? leaf
      : rt && rt.fieldsArray
        ? (v) => convertMessage(rt, v, leaf)
        : null;
    if (!one) continue;
    if (field.map) {
      for (const k of Object.keys(obj[name])) obj[name][k] = one(obj[name][k]);
    } else if (field.repeated) {
      obj[name] = obj[name].map(one);
    } else {
      obj[name] = one(obj[name]);
    }
  }
  return obj;
}

function toBigInt(v) {
  if (typeof v === 'bigint') return v;
  if (typeof v === 'object' && v !== null && 'low' in v) return BigInt(v.toString()); // Long
  return BigInt(v);
}

function toWire(v) {
  if (typeof v === 'bigint') return v.toString();
  return v;
}

// In place; returns obj. `type` is a protobufjs Type.
const withBigInts = (type, obj) => convertMessage(type, obj, toBigInt);
const forWire = (type, obj) => convertMessage(type, obj, toWire);

module.exports = { withBigInts, forWire, toBigInt };
