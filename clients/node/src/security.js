'use strict';
// TLS and bearer tokens for a pmon server started with --tls-cert/--tls-key (mutual TLS with
// --tls-client-ca) and --auth-tokens (docs/security.md). The same calls as the Python client's
// secure_channel / read_token, with JavaScript names:
//
//   const { MonitorClient, readToken } = require('pmon-client');
//   const c = new MonitorClient('127.0.0.1:50051',
//     { rootCa: 'ca.pem', token: readToken('operate.token') });   // + clientCert, clientKey
//   // any other stub: new Stub(address, null, { channelOverride: secureChannel(address, 'ca.pem', { token }) })
//
// The server's certificate is verified against `rootCa`; `token` travels on every call as
// "authorization: Bearer TOKEN" (call credentials, which grpc-js sends only over TLS).
// PEM values are a Buffer, PEM text or a file path.
const fs = require('node:fs');
const grpc = require('@grpc/grpc-js');

// PEM bytes from a Buffer, a string of PEM text, or a path; null for null/undefined.
function pem(value, what) {
  if (value === null || value === undefined) return null;
  if (Buffer.isBuffer(value)) return value;
  if (typeof value !== 'string') throw new TypeError(`${what}: a Buffer, PEM text or a file path`);
  if (value.trimStart().startsWith('-----BEGIN')) return Buffer.from(value);
  return fs.readFileSync(value);
}

// Call credentials that add "authorization: Bearer TOKEN" to every call.
function bearerToken(token) {
  if (typeof token !== 'string' || token === '' || /\s/.test(token)) {
    throw new TypeError('token: a non-empty string without blanks');
  }
  return grpc.credentials.createFromMetadataGenerator((_params, callback) => {
    const md = new grpc.Metadata();
    md.set('authorization', `Bearer ${token}`);
    callback(null, md);
  });
}

// Channel credentials: TLS verified against `rootCa`, the client's own certificate and key for a
// server that requires them (both or neither), and the bearer token when given.
function channelCredentials(rootCa, { token = null, clientCert = null, clientKey = null } = {}) {
  if (rootCa === null || rootCa === undefined) {
    throw new TypeError('rootCa: the CA that signed the server\'s certificate (PEM)');
  }
  if ((clientCert === null) !== (clientKey === null)) {
    throw new TypeError('clientCert and clientKey: give both (mutual TLS) or neither');
  }
  const tls = grpc.credentials.createSsl(pem(rootCa, 'rootCa'), pem(clientKey, 'clientKey'),
    pem(clientCert, 'clientCert'));
  return token ? grpc.credentials.combineChannelCredentials(tls, bearerToken(token)) : tls;
}

// The channel options of a secure channel: `serverName` overrides the name verified in the
// server's certificate (default: the address's host).
function channelOptions({ serverName = null, options = {} } = {}) {
  const out = { ...options };
  if (serverName) {
    out['grpc.ssl_target_name_override'] = serverName;
    out['grpc.default_authority'] = serverName;
  }
  return out;
}

// A channel with TLS and the token, for any stub (`{ channelOverride: channel }`).
function secureChannel(address, rootCa, { token = null, clientCert = null, clientKey = null,
  serverName = null, options = {} } = {}) {
  return new grpc.Channel(address, channelCredentials(rootCa, { token, clientCert, clientKey }),
    channelOptions({ serverName, options }));
}

// The bearer token of a token file: its first line (as pmon-dec's --*-token-file).
function readToken(path) {
  const token = fs.readFileSync(path, 'utf8').split('\n', 1)[0].trim();
  if (!token) throw new Error(`${path}: the first line must be the token`);
  return token;
}

module.exports = { channelCredentials, bearerToken, channelOptions, secureChannel, readToken };
