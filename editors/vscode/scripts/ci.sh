#!/bin/sh
# What CI runs for the VS Code extension: a clean install from package-lock.json, the
# grammar and unit tests plus the type check, and the .vsix. Call it from .ci/run as
# `sh editors/vscode/scripts/ci.sh`. Needs Node 20 and npm; reaches only the npm registry.
set -eu
cd "$(dirname "$0")/.."
npm ci --no-audit --no-fund
npm test
npm run package
ls -l pfman.vsix
