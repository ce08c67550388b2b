'use strict';
// ctest node_client_test: the client against real pmon-monitor processes with TLS and bearer
// tokens (docs/security.md), with a CA, certificates and a token file made by the `openssl` CLI as
// the docs say (as clients/python/tests/test_security.py does): no token is UNAUTHENTICATED, an
// observe token reads but may not train (PERMISSION_DENIED), an operate token loads, trains and
// streams; a client that trusts another CA cannot connect; a server that requires client
// certificates (--tls-client-ca) takes the client's certificate and refuses a client without one.
const test = require('node:test');
const assert = require('node:assert/strict');
const { execFileSync } = require('node:child_process');
const crypto = require('node:crypto');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const grpc = require('@grpc/grpc-js');
const {
  MonitorClient, batches, readDataset, readToken, secureChannel, channelCredentials,
} = require('../src');
const { env, startServer, stopServer } = require('./server');

const openssl = (dir, ...args) => execFileSync('openssl', args, { cwd: dir, stdio: 'pipe', timeout: 60000 });
const EC = ['-newkey', 'ec', '-pkeyopt', 'ec_paramgen_curve:P-256', '-nodes'];

// ca.key, ca.pem (self-signed) in `dir`.
function makeCa(dir, name) {
  openssl(dir, 'req', '-x509', ...EC, '-days', '2', '-keyout', 'ca.key', '-out', 'ca.pem',
    '-subj', `/CN=${name}`);
}

// NAME.key, NAME.pem for localhost / 127.0.0.1, signed by dir/ca.pem.
function makeCert(dir, name, usage) {
  openssl(dir, 'req', ...EC, '-keyout', `${name}.key`, '-out', `${name}.csr`, '-subj', `/CN=${name}`);
  fs.writeFileSync(path.join(dir, `${name}.ext`),
    `subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=${usage}\n`);
  openssl(dir, 'x509', '-req', '-in', `${name}.csr`, '-CA', 'ca.pem', '-CAkey', 'ca.key',
    '-CAcreateserial', '-days', '2', '-out', `${name}.pem`, '-extfile', `${name}.ext`);
}

const sha256 = (s) => crypto.createHash('sha256').update(s).digest('hex');

function waitReady(channel, ms) {
  return new Promise((resolve, reject) => {
    const deadline = Date.now() + ms;
    const check = () => {
      const state = channel.getConnectivityState(true);
      if (state === grpc.connectivityState.READY) return resolve();
      channel.watchConnectivityState(state, deadline, (err) => (err ? reject(err) : check()));
    };
    check();
  });
}

test('TLS and bearer tokens against a live pmon-monitor', async (t) => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'pmon_node_tls_'));
  makeCa(dir, 'pmon test CA');
  makeCert(dir, 'server', 'serverAuth');
  makeCert(dir, 'client', 'clientAuth');
  fs.mkdirSync(path.join(dir, 'other'));
  makeCa(path.join(dir, 'other'), 'another CA');
  const tokens = { observe: crypto.randomBytes(32).toString('hex'),
    operate: crypto.randomBytes(32).toString('hex') };
  fs.writeFileSync(path.join(dir, 'tokens'),
    Object.entries(tokens).map(([role, tok]) => `${role} ${sha256(tok)}\n`).join(''));
  fs.writeFileSync(path.join(dir, 'operate.token'), `${tokens.operate}\n`, { mode: 0o600 });
  const ca = path.join(dir, 'ca.pem');
  const file = env('PMON_DATASET');
  const common = ['--config', 'paper', '--listen', '127.0.0.1:0', '--plugin-dir',
    env('PMON_PLUGIN_DIR'), '--task', env('PMON_TASK'),
    '--data-dir', path.dirname(path.resolve(file)),
    '--tls-cert', path.join(dir, 'server.pem'), '--tls-key', path.join(dir, 'server.key')];
  const servers = [];
  const clients = [];
  // The certificate names localhost and 127.0.0.1; serverName verifies the name (TLS SNI takes
  // no IP address).
  const client = (opts) => {
    const c = new MonitorClient(servers[0].address, { rootCa: ca, serverName: 'localhost', ...opts });
    clients.push(c);
    return c;
  };
  try {
    servers.push(await startServer([...common, '--auth-tokens', path.join(dir, 'tokens')]));

    await t.test('no token: UNAUTHENTICATED', async () => {
      await assert.rejects(client({}).stats(), (e) => e.code === grpc.status.UNAUTHENTICATED);
    });

    await t.test('observe reads, operate loads, trains and streams', async () => {
      const observe = client({ token: tokens.observe });
      const operate = client({ token: readToken(path.join(dir, 'operate.token')) });
      assert.deepEqual((await observe.listPlugins()).loaded, []);
      await assert.rejects(observe.loadPlugin('centroid'),
        (e) => e.code === grpc.status.PERMISSION_DENIED && /needs the operate role/.test(e.details));
      await operate.loadPlugin('centroid');
      // Train is a stream: the token rides on streaming calls too.
      const progress = await operate.trainFromFile('centroid', file);
      assert.equal(progress.at(-1).done, true);
      await assert.rejects(observe.trainFromFile('centroid', file),
        (e) => e.code === grpc.status.PERMISSION_DENIED);
      assert.equal(await observe.serving(), true);
      const { examples } = readDataset(file);
      let responses = 0;
      for (const ex of examples) {
        const requests = function* () {
          yield MonitorClient.stateRequest(ex.from_state);
          for (const b of batches(ex.samples, 25)) yield MonitorClient.batchRequest(b);
        };
        for await (const r of observe.monitor(requests())) responses += r.verdict ? 1 : 0;
      }
      assert.ok(responses >= 1, `no verdict over TLS in ${examples.length} streams`);
      assert.equal((await observe.stats()).streams_total, BigInt(examples.length));
      t.diagnostic(`${responses} verdicts over TLS with the observe token`);
    });

    await t.test('a client that trusts another CA cannot connect', async () => {
      const ch = secureChannel(servers[0].address, path.join(dir, 'other', 'ca.pem'),
        { token: tokens.operate, serverName: 'localhost' });
      await assert.rejects(waitReady(ch, 3000));
      ch.close();
    });

    await t.test('a token or client certificate without TLS is refused', () => {
      assert.throws(() => new MonitorClient(servers[0].address, { token: tokens.operate }),
        /needs TLS/);
      assert.throws(() => channelCredentials(ca, { clientCert: path.join(dir, 'client.pem') }),
        /give both/);
    });

    await t.test('mutual TLS: --tls-client-ca', async () => {
      servers.push(await startServer([...common, '--tls-client-ca', ca]));
      const address = servers[1].address;
      const mutual = new MonitorClient(address, { rootCa: fs.readFileSync(ca), serverName: 'localhost',
        clientCert: path.join(dir, 'client.pem'), clientKey: path.join(dir, 'client.key') });
      clients.push(mutual);
      assert.deepEqual((await mutual.listPlugins()).loaded, []);
      const ch = secureChannel(address, ca, { serverName: 'localhost' });
      await assert.rejects(waitReady(ch, 3000));
      ch.close();
    });
  } finally {
    for (const c of clients) c.close();
    const codes = [];
    for (const s of servers) codes.push(await stopServer(s));
    fs.rmSync(dir, { recursive: true, force: true });
    assert.deepEqual(codes, servers.map(() => 0));
  }
});
