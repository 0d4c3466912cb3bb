// Server discovery: the setting, then the bundled binary, then PATH; clear failures.
import { after, test } from 'node:test';
import * as assert from 'node:assert/strict';
import * as fs from 'node:fs';
import * as os from 'node:os';
import * as path from 'node:path';
import {
  bundledServerPath,
  describeFailure,
  DiscoveryInput,
  findServer,
  resolveSettingPath,
} from '../../src/discovery';

const made: string[] = [];
after(() => {
  for (const dir of made) fs.rmSync(dir, { recursive: true, force: true });
});

function tempDir(): string {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'pfman-discovery-'));
  made.push(dir);
  return dir;
}

function writeFile(file: string, mode: number): string {
  fs.mkdirSync(path.dirname(file), { recursive: true });
  fs.writeFileSync(file, '#!/bin/sh\nexit 0\n');
  fs.chmodSync(file, mode);
  return file;
}

function input(over: Partial<DiscoveryInput>): DiscoveryInput {
  return {
    settingPath: '',
    workspaceFolder: undefined,
    extensionPath: '/nonexistent-extension',
    envPath: '',
    platform: 'linux',
    ...over,
  };
}

test('the setting wins over a bundled binary and PATH', () => {
  const root = tempDir();
  const ext = path.join(root, 'ext');
  writeFile(path.join(ext, 'server', 'pfman-lsp'), 0o755);
  const bin = path.join(root, 'bin');
  writeFile(path.join(bin, 'pfman-lsp'), 0o755);
  const mine = writeFile(path.join(root, 'mine', 'pfman-lsp'), 0o755);
  const r = findServer(input({ settingPath: mine, extensionPath: ext, envPath: bin }));
  assert.deepEqual(r, { kind: 'found', path: mine, source: 'setting' });
});

test('a relative setting resolves against the workspace folder', () => {
  const ws = tempDir();
  const exe = writeFile(path.join(ws, 'target', 'debug', 'pfman-lsp'), 0o755);
  const r = findServer(input({ settingPath: 'target/debug/pfman-lsp', workspaceFolder: ws }));
  assert.deepEqual(r, { kind: 'found', path: exe, source: 'setting' });
});

test('a leading ~ in the setting is the home directory', () => {
  assert.equal(resolveSettingPath('~/bin/pfman-lsp', '/ws'), path.join(os.homedir(), 'bin', 'pfman-lsp'));
  assert.equal(resolveSettingPath('  /abs/pfman-lsp ', '/ws'), '/abs/pfman-lsp');
});

test('a setting naming a missing file is reported and does not fall back', () => {
  const root = tempDir();
  const ext = path.join(root, 'ext');
  writeFile(path.join(ext, 'server', 'pfman-lsp'), 0o755);
  const missing = path.join(root, 'nope', 'pfman-lsp');
  const r = findServer(input({ settingPath: missing, extensionPath: ext }));
  assert.equal(r.kind, 'bad-setting');
  if (r.kind !== 'bad-setting') return;
  assert.equal(r.reason, 'no such file');
  const msg = describeFailure(r);
  assert.match(msg, /pfman\.server\.path/);
  assert.ok(msg.includes(missing), msg);
  assert.match(msg, /no such file/);
});

test('a setting naming a directory or a non-executable file says which', () => {
  const root = tempDir();
  const dir = findServer(input({ settingPath: root }));
  assert.equal(dir.kind, 'bad-setting');
  if (dir.kind === 'bad-setting') assert.match(dir.reason, /directory/);
  const plain = writeFile(path.join(root, 'pfman-lsp'), 0o644);
  const r = findServer(input({ settingPath: plain }));
  assert.equal(r.kind, 'bad-setting');
  if (r.kind === 'bad-setting') assert.match(r.reason, /not executable/);
  // The setting's file is the user's: discovery must not chmod it.
  assert.equal(fs.statSync(plain).mode & 0o111, 0);
});

test('the bundled binary is used when the setting is empty, before PATH', () => {
  const root = tempDir();
  const ext = path.join(root, 'ext');
  const bundled = writeFile(path.join(ext, 'server', 'pfman-lsp'), 0o755);
  const bin = path.join(root, 'bin');
  writeFile(path.join(bin, 'pfman-lsp'), 0o755);
  for (const settingPath of ['', '   ', undefined]) {
    const r = findServer(input({ settingPath, extensionPath: ext, envPath: bin }));
    assert.deepEqual(r, { kind: 'found', path: bundled, source: 'bundled' });
  }
});

test('a bundled binary that lost its executable bit gets it back', () => {
  const ext = tempDir();
  const bundled = writeFile(path.join(ext, 'server', 'pfman-lsp'), 0o644);
  const r = findServer(input({ extensionPath: ext }));
  assert.deepEqual(r, { kind: 'found', path: bundled, source: 'bundled' });
  assert.notEqual(fs.statSync(bundled).mode & 0o100, 0);
});

test('PATH is searched in order and skips entries that cannot run', () => {
  const root = tempDir();
  const a = path.join(root, 'a');
  const b = path.join(root, 'b');
  const c = path.join(root, 'c');
  writeFile(path.join(a, 'pfman-lsp'), 0o644); // not executable: skipped
  fs.mkdirSync(path.join(b, 'pfman-lsp'), { recursive: true }); // a directory: skipped
  const good = writeFile(path.join(c, 'pfman-lsp'), 0o755);
  writeFile(path.join(root, 'd', 'pfman-lsp'), 0o755); // later: not chosen
  const envPath = [path.join(root, 'missing'), a, '', b, c, path.join(root, 'd')].join(':');
  const r = findServer(input({ envPath }));
  assert.deepEqual(r, { kind: 'found', path: good, source: 'path' });
});

test('nothing found: the message names the three places and the setting', () => {
  const root = tempDir();
  const ext = path.join(root, 'ext');
  const r = findServer(input({ extensionPath: ext, envPath: `${root}:${path.join(root, 'x')}` }));
  assert.equal(r.kind, 'not-found');
  if (r.kind !== 'not-found') return;
  assert.equal(r.bundledPath, path.join(ext, 'server', 'pfman-lsp'));
  assert.deepEqual(r.pathDirs, [root, path.join(root, 'x')]);
  const msg = describeFailure(r);
  assert.match(msg, /pfman\.server\.path/);
  assert.ok(msg.includes(r.bundledPath), msg);
  assert.match(msg, /pfman-lsp on PATH \(2 directories/);
  assert.match(msg, /Restart Language Server/);
});

test('an empty PATH is described as empty', () => {
  const r = findServer(input({ envPath: undefined }));
  assert.equal(r.kind, 'not-found');
  if (r.kind === 'not-found') assert.match(describeFailure(r), /PATH is empty/);
});

test('on Windows the binary is pfman-lsp.exe, bundled and on PATH', () => {
  assert.equal(bundledServerPath('/ext', 'win32'), path.join('/ext', 'server', 'pfman-lsp.exe'));
  assert.equal(bundledServerPath('/ext', 'linux'), path.join('/ext', 'server', 'pfman-lsp'));
  const root = tempDir();
  const first = path.join(root, 'first');
  writeFile(path.join(first, 'pfman-lsp.cmd'), 0o644); // a wrapper script: not spawnable
  writeFile(path.join(first, 'pfman-lsp'), 0o755); // no .exe: not a Windows program
  const exe = writeFile(path.join(root, 'second', 'pfman-lsp.exe'), 0o644); // Windows has no x bit
  const envPath = `${first};"${path.join(root, 'second')}"`; // ';' separates, quotes are allowed
  const r = findServer(input({ platform: 'win32', envPath }));
  assert.deepEqual(r, { kind: 'found', path: exe, source: 'path' });
});
