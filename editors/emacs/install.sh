#!/usr/bin/env bash
# Installs the Emacs the language server's eglot client test drives: Debian's
# `emacs-nox` (28.2) and `elpa-eglot` (1.9; push diagnostics, UTF-16), with apt-get
# (as root, else with sudo). Safe to run again: what is already there is kept.
# Prints the emacs found. The test (crates/pfman-lsp/tests/emacs.rs) finds it on PATH.
set -euo pipefail

if ! command -v emacs >/dev/null 2>&1 || [ ! -d /usr/share/emacs/site-lisp/elpa-src ] \
    || ! ls -d /usr/share/emacs/site-lisp/elpa-src/eglot-* >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1; then
        sudo=""
        [ "$(id -u)" -eq 0 ] || sudo="sudo"
        $sudo apt-get update -qq || true
        DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
            emacs-nox elpa-eglot >/dev/null
    else
        echo "install.sh: no apt-get: install Emacs 28+ with eglot by hand" >&2
        exit 1
    fi
fi

echo "$(command -v emacs): $(emacs --version | head -1)"
