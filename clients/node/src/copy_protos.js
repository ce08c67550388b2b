'use strict';
// `npm pack` / `npm publish` (prepack): copies the protos this client loads into ./protos, so a
// packed client needs no pmon checkout. Run from clients/node inside the checkout.
const fs = require('node:fs');
const path = require('node:path');
const { protoRoots, protoFiles, PACKAGE_DIR } = require('./protos');

const roots = protoRoots();
const out = path.join(PACKAGE_DIR, 'protos');
for (const rel of protoFiles(roots)) {
  const src = roots.includeDirs.map((d) => path.join(d, rel)).find((p) => fs.existsSync(p));
  const dst = path.join(out, rel);
  if (path.resolve(src) === path.resolve(dst)) continue;
  fs.mkdirSync(path.dirname(dst), { recursive: true });
  fs.copyFileSync(src, dst);
}
console.log(`copied ${protoFiles(roots).length} protos to ${out}`);
