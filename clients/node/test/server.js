'use strict';
// The test's pmon-monitor process: started with `args`, ready once it prints its
// "listening on HOST:PORT" line on stdout (services/common serve.h); stderr is kept for messages.
const { spawn } = require('node:child_process');
const readline = require('node:readline');

const env = (name) => {
  if (!process.env[name]) throw new Error(`${name} is not set (run through ctest)`);
  return process.env[name];
};

function startServer(args) {
  const proc = spawn(env('PMON_MONITOR'), args, { stdio: ['ignore', 'pipe', 'pipe'] });
  let stderr = '';
  proc.stderr.on('data', (d) => { stderr += d; });
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => { proc.kill(); reject(new Error(`no listening line: ${stderr}`)); },
      30000);
    const lines = readline.createInterface({ input: proc.stdout });
    lines.once('line', (line) => {
      clearTimeout(timer);
      if (!line.startsWith('listening on ')) {
        proc.kill();
        reject(new Error(`unexpected first line ${line}: ${stderr}`));
      } else {
        resolve({ proc, address: line.split(' ').pop() });
      }
    });
  });
}

// SIGTERM, then the exit code (0 for a graceful shutdown).
function stopServer(server) {
  server.proc.kill('SIGTERM');
  return new Promise((resolve) => server.proc.on('exit', (code) => resolve(code)));
}

module.exports = { env, startServer, stopServer };
