'use strict';
// Where the .proto files are and how they are loaded. A packed client (npm pack) carries them in
// ./protos (src/copy_protos.js); in a pmon checkout they are read in place from ../../proto and the
// monitor's copy of grpc/health/v1/health.proto.
const fs = require('node:fs');
const path = require('node:path');
const protobuf = require('protobufjs');

const PACKAGE_DIR = path.join(__dirname, '..');
const REPO_DIR = path.join(PACKAGE_DIR, '..', '..');

function protoRoots() {
  const packed = path.join(PACKAGE_DIR, 'protos');
  if (fs.existsSync(path.join(packed, 'pmon', 'v1', 'monitor.proto'))) {
    return { includeDirs: [packed], health: 'grpc/health/v1/health.proto' };
  }
  const repo = path.join(REPO_DIR, 'proto');
  const health = path.join(REPO_DIR, 'services', 'monitor', 'test', 'protos');
  if (!fs.existsSync(path.join(repo, 'pmon', 'v1', 'monitor.proto'))) {
    throw new Error(`pmon protos not found in ${packed} or ${repo}`);
  }
  return { includeDirs: [repo, health], health: 'grpc/health/v1/health.proto' };
}

// Every pmon.v1 file plus health, as paths relative to the include dirs.
function protoFiles(roots = protoRoots()) {
  const v1 = fs.readdirSync(path.join(roots.includeDirs[0], 'pmon', 'v1'))
    .filter((f) => f.endsWith('.proto')).sort().map((f) => `pmon/v1/${f}`);
  return [...v1, roots.health];
}

// protobufjs reflection of the same files: message types for the .pmds reader and for the
// int64 ↔ BigInt conversion (fields are found from the types, not listed by hand).
let cachedRoot = null;
function reflectionRoot() {
  if (cachedRoot) return cachedRoot;
  const roots = protoRoots();
  const root = new protobuf.Root();
  root.resolvePath = (origin, target) => {
    for (const dir of roots.includeDirs) {
      const p = path.join(dir, target);
      if (fs.existsSync(p)) return p;
    }
    return protobuf.util.path.resolve(origin, target);
  };
  root.loadSync(protoFiles(roots), { keepCase: true });
  root.resolveAll();
  cachedRoot = root;
  return root;
}

module.exports = { protoRoots, protoFiles, reflectionRoot, PACKAGE_DIR, REPO_DIR };
