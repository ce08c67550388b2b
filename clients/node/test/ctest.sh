#!/bin/sh
# ctest runner of the Node.js client. `ctest.sh install BUILD_DIR PACKAGE_DIR` runs `npm ci` of the
# committed package-lock.json into BUILD_DIR/node_modules (the fixture node_client_modules),
# from npm's cache when it holds the pinned versions (--prefer-offline: no network then), else
# from the registry; `ctest.sh test BUILD_DIR PACKAGE_DIR` runs node's test runner on
# PACKAGE_DIR/test (client.test.js, and security.test.js: TLS + tokens, certificates from the
# openssl CLI) with those modules on NODE_PATH, so the checkout holds no node_modules. Exit 77
# (ctest: skipped) only when node or npm is not installed.
set -eu
mode=$1 build=$2 pkg=$3
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "node/npm not installed (scripts/install-deps.sh installs them): skipped"
  exit 77
fi
case $mode in
  install)
    mkdir -p "$build"
    cp "$pkg/package.json" "$pkg/package-lock.json" "$build/"
    exec npm ci --prefix "$build" --prefer-offline --no-audit --no-fund --ignore-scripts \
      --loglevel=error
    ;;
  test)
    NODE_PATH="$build/node_modules" exec node --test "$pkg/test/client.test.js" \
      "$pkg/test/security.test.js"
    ;;
esac
echo "usage: ctest.sh install|test BUILD_DIR PACKAGE_DIR" >&2
exit 2
