#!/bin/sh
# Packages the extension (optionally with a pfman-lsp binary inside), installs the .vsix
# into a fresh code-server profile, serves a copy of e2e/workspace with it, drives it with
# drive.js, then stops code-server. Exits with drive.js's status: non-zero unless every
# expectation held.
#
# Usage: e2e/run-e2e.sh [--server PATH_TO_PFMAN_LSP] [--port N] [--keep] [--shots DIR] [-- DRIVE_ARGS...]
#   --keep leaves the temporary .vsix, workspace copy and code-server profile (with its logs).
#   DRIVE_ARGS are drive.js's steps, after --url/--workspace (e.g. --open errors.pf
#   --expect-problem errors.pf:E0001 --screenshot /tmp/p.png). Without them, the whole
#   scenario below runs (it needs --server) and saves its screenshots in DIR (default
#   e2e/out/; `--shots e2e` replaces the committed ones). See ../README.md.
# Environment: CODE_SERVER_DIR (default /opt/code-server, made by e2e/setup.sh).
set -eu

HERE=$(cd "$(dirname "$0")" && pwd)
EXT=$(cd "$HERE/.." && pwd)
CS=${CODE_SERVER_DIR:-/opt/code-server}
SERVER=
PORT=18080
KEEP=
SHOTS=$HERE/out
while [ $# -gt 0 ]; do
  case $1 in
    --server) SERVER=${2:?--server needs a path}; shift 2 ;;
    --port) PORT=${2:?--port needs a number}; shift 2 ;;
    --keep) KEEP=1; shift ;;
    --shots) SHOTS=${2:?--shots needs a folder}; shift 2 ;;
    --) shift; break ;;
    *) echo "run-e2e.sh: unknown argument $1 (drive.js arguments go after --)" >&2; exit 2 ;;
  esac
done

# The whole scenario: highlighting, hover, diagnostics and the code's link into the docs,
# Format Document, a scene's diagnostics and Go to Definition from its shader name.
if [ $# -eq 0 ]; then
  [ -n "$SERVER" ] || { echo "run-e2e.sh: the whole scenario needs --server PATH_TO_PFMAN_LSP" >&2; exit 2; }
  mkdir -p "$SHOTS"
  SHOTS=$(cd "$SHOTS" && pwd)
  set -- \
    --open plastic.pf --expect-language pfman --min-colours 8 --screenshot "$SHOTS/highlight.png" \
    --open fixed.pf --hover shade --expect-hover varying --expect-hover 'fixed<16,8>' \
      --expect-hover 'step 1/256' --screenshot "$SHOTS/hover.png" \
    --open errors.pf --expect-problem errors.pf:E0001 --screenshot "$SHOTS/problems.png" \
    --click-code E0001 --expect-tab diagnostics.md --screenshot "$SHOTS/docs-link.png" \
    --open ugly.pf --format --expect-formatted "$HERE/expected/ugly.pf" --screenshot "$SHOTS/format.png" \
    --open scene.rib --expect-language 'RenderMan scene (RIB)' --expect-problem scene.rib:E0731 \
      --screenshot "$SHOTS/scene.png" \
    --goto tinted --expect-tab fixed.pf --expect-line 3 --screenshot "$SHOTS/goto.png"
fi

ENTRY=$CS/package/out/node/entry.js
[ -f "$ENTRY" ] || {
  echo "run-e2e.sh: no code-server in $CS; run $HERE/setup.sh $CS first" >&2; exit 2; }
if [ -n "$SERVER" ] && [ ! -x "$SERVER" ]; then
  echo "run-e2e.sh: --server $SERVER is not an executable file" >&2; exit 2
fi

TMP=$(mktemp -d)
PGID=
PLACED=
cleanup() {
  if [ -n "$PGID" ]; then
    kill -TERM "-$PGID" 2>/dev/null || true
    i=0
    while [ $i -lt 20 ] && kill -0 "-$PGID" 2>/dev/null; do sleep 0.5; i=$((i + 1)); done
    kill -KILL "-$PGID" 2>/dev/null || true
  fi
  if [ -n "$PLACED" ]; then rm -rf "$EXT/server"; fi
  if [ -z "$KEEP" ]; then rm -rf "$TMP"; else echo "kept $TMP"; fi
}
trap cleanup EXIT INT TERM

# 1. The .vsix, with the server bundled when one is given.
cd "$EXT"
[ -d node_modules ] || npm ci
if [ -n "$SERVER" ]; then
  if [ -e server ]; then echo "run-e2e.sh: $EXT/server exists; move it away first" >&2; exit 2; fi
  mkdir server && PLACED=1
  cp "$SERVER" server/pfman-lsp && chmod 755 server/pfman-lsp
fi
npx vsce package --out "$TMP/pfman.vsix" >"$TMP/vsce.log" 2>&1 || { cat "$TMP/vsce.log"; exit 1; }
echo "packaged $TMP/pfman.vsix$([ -n "$SERVER" ] && echo " with $SERVER as server/pfman-lsp")"

# 2. A fresh profile with the .vsix installed, and code-server serving a copy of the
#    workspace from it, in its own process group so that it stops whole.
cp -r "$HERE/workspace" "$TMP/ws"
PROFILE=$TMP/profile/user
mkdir -p "$PROFILE/User" "$TMP/profile/exts"
echo '{"workbench.startupEditor":"none","security.workspace.trust.enabled":false}' \
  >"$PROFILE/User/settings.json"
node "$ENTRY" --user-data-dir "$PROFILE" --extensions-dir "$TMP/profile/exts" \
  --install-extension "$TMP/pfman.vsix" --force >"$TMP/install.log" 2>&1 ||
  { cat "$TMP/install.log"; echo "run-e2e.sh: code-server could not install the .vsix" >&2; exit 1; }
setsid sh -c 'echo $$ >"$1/pgid.tmp" && mv "$1/pgid.tmp" "$1/pgid"
  exec node "$2" --auth none --bind-addr "127.0.0.1:$3" --disable-telemetry \
    --disable-update-check --user-data-dir "$1/profile/user" \
    --extensions-dir "$1/profile/exts" "$1/ws" >"$1/server.log" 2>&1' \
  sh "$TMP" "$ENTRY" "$PORT" &
i=0
until [ -s "$TMP/pgid" ]; do
  i=$((i + 1))
  [ $i -le 100 ] || { echo "run-e2e.sh: code-server did not start" >&2; exit 1; }
  sleep 0.1
done
PGID=$(cat "$TMP/pgid")
i=0
until curl -fsS "http://127.0.0.1:$PORT/healthz" >/dev/null 2>&1; do
  i=$((i + 1))
  [ $i -le 120 ] || {
    tail -n 20 "$TMP/server.log" >&2
    echo "run-e2e.sh: code-server did not answer on port $PORT within 60 s" >&2; exit 1; }
  sleep 0.5
done
echo "code-server up on 127.0.0.1:$PORT (process group $PGID)"

# 3. Drive it.
cd "$HERE"
[ -d node_modules ] || npm ci
status=0
node drive.js --url "http://127.0.0.1:$PORT" --workspace "$TMP/ws" "$@" || status=$?

# The extension's output channels (its log, the server's stderr, the LSP trace), for the record.
if [ -d "$PROFILE/logs" ]; then
  for log in "$PROFILE"/logs/*/exthost*/output_logging_*/*"pfman Language Server"*.log; do
    if [ -s "$log" ]; then echo "--- $(basename "$log")"; tail -n 40 "$log"; fi
  done
fi
exit $status
