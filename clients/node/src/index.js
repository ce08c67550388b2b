'use strict';
// pmon-client for Node.js: the monitor server's gRPC API, TLS and bearer tokens, and the .pmds
// dataset reader. 64-bit integers (stamp_ns and every other int64/uint64 field) are BigInt in
// and out. README.md.
const { MonitorClient, batches, samplesToBatch, toStruct, fromStruct } = require('./client');
const security = require('./security');
const dataset = require('./dataset');

module.exports = {
  MonitorClient, batches, samplesToBatch, toStruct, fromStruct, ...security, ...dataset,
};
