#!/bin/sh
# Installs a real VS Code workbench for the end-to-end run (run-e2e.sh): code-server from
# the npm registry, and Debian's chromium to drive it headless. Nothing is downloaded from
# outside the package registries (apt and npm): the post-install scripts that would fetch
# ripgrep and prebuilt binaries are skipped, Debian's ripgrep stands in, and the native
# modules are rebuilt against the system's Node headers.
#
# Usage: setup.sh [DIR]   (default /opt/code-server; needs root or sudo for apt-get, and
#   Node.js 20 with npm). Takes a few minutes; safe to run again. code-server 4.100.x is
#   the last release line that runs on Node 20.
set -eu

DIR=${1:-/opt/code-server}
VERSION=4.100.3

SUDO=
[ "$(id -u)" -eq 0 ] || SUDO=sudo
command -v npm >/dev/null 2>&1 || { echo "setup.sh: npm is missing (install Node.js 20)" >&2; exit 2; }
command -v apt-get >/dev/null 2>&1 || { echo "setup.sh: no apt-get: install chromium, ripgrep, pkg-config and libkrb5-dev by hand" >&2; exit 2; }

# chromium drives the workbench; ripgrep replaces the one @vscode/ripgrep would download;
# libkrb5-dev and pkg-config build code-server's kerberos module.
$SUDO apt-get update -qq || true
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
  chromium ripgrep pkg-config libkrb5-dev build-essential python3 >/dev/null

mkdir -p "$DIR"
cd "$DIR"
if [ ! -f package/package.json ]; then
  npm pack "code-server@$VERSION" >/dev/null
  tar xzf "code-server-$VERSION.tgz"
  rm -f "code-server-$VERSION.tgz"
fi

# VS Code's own server (lib/vscode) and its built-in extensions
cd package/lib/vscode
npm install --omit=dev --ignore-scripts --no-audit --no-fund
mkdir -p node_modules/@vscode/ripgrep/bin
cp "$(command -v rg)" node_modules/@vscode/ripgrep/bin/rg
npm_config_yes=true npm rebuild
ln -sfn node_modules node_modules.asar
(cd bin/remote-cli && ln -sfn code-linux.sh code-server)
(cd bin/helpers && ln -sfn browser-linux.sh browser.sh)
(cd extensions && npm install --omit=dev --ignore-scripts --no-audit --no-fund)

# code-server's wrapper around it
cd ../..
npm install --omit=dev --ignore-scripts --no-audit --no-fund
(cd node_modules/argon2 && ../.bin/node-pre-gyp install --build-from-source --nodedir=/usr)

node out/node/entry.js --version
echo "setup.sh: code-server $VERSION ready in $DIR (node $DIR/package/out/node/entry.js)"
