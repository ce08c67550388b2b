'use strict';
// ctest node_client_test (node's built-in runner): the .pmds reader on a file written by
// `pmon simulate`, checked against the C++ reader (`pmon dataset info --json`, `pmon dataset
// export-csv`) and the records' CRC-32 (a flipped bit names the record; PMONDS01 still reads),
// and the client against a real pmon-monitor process on 127.0.0.1:0 — health,
// plugins, Train from the server's file and from streamed examples, a Monitor stream per example
// whose every verdict equals Recognize on the same window, and the stats, with BigInt stamps.
//
// Environment (set by clients/node/CMakeLists.txt): PMON_BIN (the pmon tool), PMON_MONITOR (the
// server), PMON_PLUGIN_DIR, PMON_TASK, PMON_DATASET (the simulated .pmds file).
const test = require('node:test');
const assert = require('node:assert/strict');
const { execFileSync } = require('node:child_process');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const grpc = require('@grpc/grpc-js');
const {
  MonitorClient, batches, samplesToBatch, readDataset, iterExamples, perEvent, DatasetError,
  crc32, crc32Table,
} = require('../src');
const { env, startServer, stopServer } = require('./server');
const BATCH = 25;

test('the .pmds reader agrees with the C++ reader', () => {
  const file = env('PMON_DATASET');
  const ds = readDataset(file);
  const info = JSON.parse(execFileSync(env('PMON_BIN'), ['dataset', 'info', file, '--json']));
  assert.equal(ds.header.format, 'pmon.dataset.v1');
  assert.equal(ds.header.version, 1);
  assert.equal(ds.examples.length, info.examples);
  assert.equal(ds.header.sample_rate_hz, info.sample_rate_hz);
  assert.equal(ds.header.task, info.task);
  assert.deepEqual(perEvent(ds), info.per_event);
  assert.deepEqual(Object.keys(perEvent(ds)), ds.header.event_names); // vocabulary order
  const mean = ds.examples.reduce((a, e) => a + e.samples.stamp_ns.length, 0) / ds.examples.length;
  assert.ok(Math.abs(mean - info.mean_samples_per_example) < 1e-9);
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'pmon_node_'));
  try {
    const csv = path.join(dir, 'ex.csv');
    execFileSync(env('PMON_BIN'), ['dataset', 'export-csv', file, '--example', '1', '--out', csv]);
    const [head, ...rows] = fs.readFileSync(csv, 'utf8').trim().split('\n');
    const cols = head.split(',');
    const s = ds.examples[1].samples;
    assert.equal(rows.length, s.stamp_ns.length);
    rows.forEach((row, i) => {
      const v = row.split(',');
      assert.equal(BigInt(v[0]), s.stamp_ns[i]);
      for (const axis of ['fx', 'fy', 'fz', 'tx', 'ty', 'tz']) {
        assert.equal(Number(v[cols.indexOf(axis)]), s[axis][i], `${i} ${axis}`);
      }
    });
    assert.equal(typeof s.stamp_ns[0], 'bigint');
    assert.equal(s.stamp_ns[1] - s.stamp_ns[0], 2000000n); // 500 Hz
    assert.equal([...iterExamples(file)].length, ds.examples.length);
    // Damaged files are errors naming the part.
    const data = fs.readFileSync(file);
    const bad = path.join(dir, 'bad.pmds');
    fs.writeFileSync(bad, data.subarray(0, data.length - 10));
    assert.throws(() => readDataset(bad), (e) => e instanceof DatasetError &&
      /example 3: truncated/.test(e.message));
    fs.writeFileSync(bad, Buffer.concat([Buffer.from('PMONDS99'), data.subarray(8)]));
    assert.throws(() => readDataset(bad), /not a pmon dataset/);
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

// { at, prefix, size } of each record of a PMONDS02 file, from the layout in
// docs/dataset-format.md, apart from the reader under test.
function recordSpans(data) {
  const spans = [];
  let at = 8;
  while (at < data.length) {
    let size = 0;
    let k = 0;
    for (;;) {
      const b = data[at + k];
      size += (b & 0x7f) * 2 ** (7 * k);
      k += 1;
      if (!(b & 0x80)) break;
    }
    spans.push({ at, prefix: k, size });
    at += k + size + 4;
  }
  assert.equal(at, data.length);
  return spans;
}

test('the .pmds reader checks every record\'s CRC-32 and still reads PMONDS01', () => {
  // The CRC-32/IEEE check value; the table version stands in where zlib.crc32 is missing.
  assert.equal(crc32Table(Buffer.from('123456789')), 0xcbf43926);
  assert.equal(crc32(Buffer.from('123456789')), 0xcbf43926);
  const file = env('PMON_DATASET');
  const data = fs.readFileSync(file);
  assert.equal(data.subarray(0, 8).toString('latin1'), 'PMONDS02');
  const spans = recordSpans(data);
  const { examples } = readDataset(file);
  assert.equal(spans.length, 1 + examples.length);
  for (const { at, prefix, size } of spans) {
    const end = at + prefix + size;
    assert.equal(data.readUInt32LE(end), crc32Table(data.subarray(at, end)));
  }
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'pmon-node-crc-'));
  try {
    const bad = path.join(dir, 'flipped.pmds');
    for (const [record, what] of [[3, 'example 2'], [0, 'header']]) {
      const { at, prefix, size } = spans[record];
      const flipped = Buffer.from(data);
      flipped[at + prefix + Math.floor(size / 2)] ^= 0x08;
      fs.writeFileSync(bad, flipped);
      const message = new RegExp(`${what}: checksum mismatch \\(stored 0x[0-9a-f]{8}, ` +
        `computed 0x[0-9a-f]{8}\\) \\(record ${record} at byte ${at}\\)`);
      assert.throws(() => readDataset(bad), (e) => e instanceof DatasetError &&
        message.test(e.message));
    }
    // The first framing: the same records without their checksums.
    const v1 = path.join(dir, 'v1.pmds');
    fs.writeFileSync(v1, Buffer.concat([Buffer.from('PMONDS01'),
      ...spans.map(({ at, prefix, size }) => data.subarray(at, at + prefix + size))]));
    assert.deepEqual(readDataset(v1).examples, examples);
    fs.truncateSync(v1, fs.statSync(v1).size - 3);
    assert.throws(() => readDataset(v1), new RegExp(`example ${examples.length - 1}: truncated`));
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }
});

test('the client against a live pmon-monitor', async (t) => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'pmon_node_srv_'));
  const server = await startServer(['--config', 'paper', '--listen', '127.0.0.1:0', '--plugin-dir', env('PMON_PLUGIN_DIR'),
    '--task', env('PMON_TASK'), '--model-dir', path.join(dir, 'models'),
    '--data-dir', path.dirname(path.resolve(env('PMON_DATASET')))]);
  const c = new MonitorClient(server.address);
  try {
    await c.waitReady();
    assert.equal(await c.serving(), false);
    assert.ok((await c.listPlugins()).available.includes('centroid'));
    await assert.rejects(c.loadPlugin('nope'), (e) => e.code === grpc.status.NOT_FOUND);
    // Typed plugin options: a Struct on the wire, checked by the plugin against its own message.
    await assert.rejects(c.loadPlugin('centroid', { throw_in_recognise: true }),
      (e) => e.code === grpc.status.INVALID_ARGUMENT
        && e.details.includes('centroid.throw_in_recognise'));
    const loaded = await c.loadPlugin('centroid', { throw_in_recognize: false });
    assert.equal(loaded.trained, false);
    assert.deepEqual(loaded.config, { throw_in_recognize: false });
    assert.deepEqual((await c.listPlugins()).loaded[0].config, { throw_in_recognize: false });

    const file = env('PMON_DATASET');
    const { examples } = readDataset(file);
    // Train from the server's copy of the file, then again from examples streamed by the client
    // (their BigInt stamps go out as int64).
    let progress = await c.trainFromFile('centroid', file);
    assert.equal(progress.at(-1).done, true);
    assert.equal(progress.at(-1).examples, examples.length);
    progress = await c.train({ plugin: 'centroid' }, examples);
    assert.equal(progress.at(-1).done, true);
    assert.equal(progress.at(-1).examples, examples.length);
    assert.equal(await c.serving(), true);

    // One Monitor stream per example, in its from_state, batches of 25 samples.
    let verdicts = 0;
    for (const ex of examples) {
      const requests = function* () {
        yield MonitorClient.stateRequest(ex.from_state);
        yield MonitorClient.motionRequest(ex.event);  // accepted; the server has no blank
        for (const b of batches(ex.samples, BATCH)) yield MonitorClient.batchRequest(b);
      };
      const events = new Map();
      for await (const r of c.monitor(requests())) {
        if (r.event) {
          assert.equal(typeof r.event.trigger_stamp_ns, 'bigint');
          events.set(r.event.event_id, r.event);
          continue;
        }
        const v = r.verdict;
        verdicts += 1;
        assert.ok(events.has(v.event_id), `verdict ${v.event_id} answers a detected event`);
        assert.equal(v.from_state, ex.from_state);
        // The verdict's window, cut from the example by its BigInt stamps, gives the same answer
        // through Recognize.
        const s = ex.samples.stamp_ns;
        const i0 = s.indexOf(v.window_start_stamp_ns);
        const i1 = s.indexOf(v.window_end_stamp_ns);
        const it = s.indexOf(v.trigger_stamp_ns);
        assert.ok(i0 >= 0 && i1 > i0 && it >= i0, 'window stamps are the example\'s');
        const single = await c.recognize(ex.from_state, samplesToBatch(ex.samples, i0, i1 + 1),
          it - i0);
        assert.equal(single.event, v.event);
        assert.ok(Math.abs(single.confidence - v.confidence) < 1e-12);
      }
    }
    assert.ok(verdicts >= 1, `no verdict in ${examples.length} streamed examples`);
    t.diagnostic(`${verdicts} verdicts over ${examples.length} streams, each equal to Recognize`);
    const stats = await c.stats();
    assert.equal(typeof stats.verdicts_total, 'bigint');
    assert.ok(stats.verdicts_total >= BigInt(verdicts));
    assert.equal(stats.streams_total, BigInt(examples.length));
    assert.deepEqual(stats.plugins[0].config, { throw_in_recognize: false });
    // Typed fusion options: a violated rule names field, value and rule; nothing changes.
    const bad = { datasetPath: file, options: { tau: 1.5 } };
    await assert.rejects(c.calibrate('calibrated_product', bad),
      (e) => e.code === grpc.status.INVALID_ARGUMENT
        && e.details.includes('options.tau = 1.5. Violated constraint: tau <= 1'));
    assert.equal((await c.stats()).fusion.policy, 'product');
  } finally {
    c.close();
    const code = await stopServer(server);
    fs.rmSync(dir, { recursive: true, force: true });
    assert.equal(code, 0);
  }
});
