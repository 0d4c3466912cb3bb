// The initialization options sent to pfman-lsp (preset, docsUrl, maxError) and the code links.
import { after, test } from 'node:test';
import * as assert from 'node:assert/strict';
import * as fs from 'node:fs';
import * as os from 'node:os';
import * as path from 'node:path';
import { pathToFileURL } from 'node:url';
import {
  bundledDocsFile,
  bundledDocsUrl,
  docsLine,
  headingLines,
  initializationOptions,
} from '../../src/options';

const root = path.resolve(__dirname, '..');
const made: string[] = [];
after(() => {
  for (const dir of made) fs.rmSync(dir, { recursive: true, force: true });
});

const BUNDLED = 'file:///ext/docs';

test('by default: pixelflow, the bundled docs, and no maxError (the server default)', () => {
  for (const unset of [undefined, null, '']) {
    const r = initializationOptions({ preset: undefined, docsUrl: unset, maxError: unset }, BUNDLED);
    assert.deepEqual(r, { options: { preset: 'pixelflow', docsUrl: BUNDLED }, problems: [] });
  }
  // an extension without bundled docs sends no docsUrl: the server then omits codeDescription
  const none = initializationOptions({ preset: 'pixelflow', docsUrl: '', maxError: null }, undefined);
  assert.deepEqual(none.options, { preset: 'pixelflow' });
  assert.ok(!('docsUrl' in none.options));
});

test('the settings are passed on: preset, a docs URL (without its trailing slash), maxError', () => {
  const r = initializationOptions(
    { preset: ' pxpl5 ', docsUrl: ' https://docs.example/pfman/docs/ ', maxError: 0.001 },
    BUNDLED,
  );
  assert.deepEqual(r, {
    options: { preset: 'pxpl5', docsUrl: 'https://docs.example/pfman/docs', maxError: 0.001 },
    problems: [],
  });
  // JSON carries the number as a number, as the server reads it
  assert.equal(JSON.stringify(r.options), '{"preset":"pxpl5","docsUrl":"https://docs.example/pfman/docs","maxError":0.001}');
});

test('a maxError that is not a positive number is left out, and said why', () => {
  for (const bad of [0, -0.5, Number.NaN, Number.POSITIVE_INFINITY, '0.01', true, [0.1]]) {
    const r = initializationOptions({ preset: 'pixelflow', docsUrl: '', maxError: bad }, BUNDLED);
    assert.ok(!('maxError' in r.options), `${String(bad)}: ${JSON.stringify(r.options)}`);
    assert.equal(r.problems.length, 1, String(bad));
    assert.match(r.problems[0], /pfman\.maxError/);
    assert.match(r.problems[0], /positive number/);
    assert.match(r.problems[0], /default/);
  }
});

test('a docs URL that is not absolute falls back to the bundled docs, and says so', () => {
  for (const bad of ['docs', '/srv/pfman/docs', 'https://a b/docs']) {
    const r = initializationOptions({ preset: 'pixelflow', docsUrl: bad, maxError: null }, BUNDLED);
    assert.equal(r.options.docsUrl, BUNDLED, bad);
    assert.equal(r.problems.length, 1, bad);
    assert.match(r.problems[0], /pfman\.docsUrl/);
    assert.match(r.problems[0], /absolute URL/);
  }
});

test('the bundled docs URL is the file: URL of the extension docs folder, when the file is there', () => {
  const ext = fs.mkdtempSync(path.join(os.tmpdir(), 'pfman-options-'));
  made.push(ext);
  assert.equal(bundledDocsUrl(ext), undefined);
  fs.mkdirSync(path.join(ext, 'docs'));
  fs.writeFileSync(bundledDocsFile(ext), '# Diagnostics\n');
  assert.equal(bundledDocsUrl(ext), pathToFileURL(path.join(ext, 'docs')).href);
  // the server appends /diagnostics.md#anchor to it: that is the bundled file
  const link = new URL(`${bundledDocsUrl(ext)}/diagnostics.md#e0001-expected`);
  assert.equal(path.resolve(decodeURIComponent(link.pathname)), path.resolve(bundledDocsFile(ext)));
});

test('every code of docs/diagnostics.md has its heading line', () => {
  const file = path.join(root, '..', '..', 'docs', 'diagnostics.md');
  const text = fs.readFileSync(file, 'utf8');
  const lines = text.split('\n');
  const headings = headingLines(text);
  const codes = lines.filter((l) => /^### [A-Z]\d{4}:/.test(l)).map((l) => l.slice(4, 9));
  assert.ok(codes.length > 100, `${codes.length} codes`);
  assert.equal(headings.size, new Set(codes).size);
  for (const [code, line] of headings) {
    assert.ok(lines[line - 1].startsWith(`### ${code}:`), `${code} at ${line}: ${lines[line - 1]}`);
  }
  assert.ok(headings.has('E0001') && headings.has('E0601'));
  assert.deepEqual([...headingLines('x\r\n### E0002: b\r\n### W0100 : c\n##### E0003: no')], [
    ['E0002', 2],
    ['W0100', 3],
  ]);
});

test('a link into the bundled docs opens at the code heading; other links are kept', () => {
  const file = '/ext/docs/diagnostics.md';
  const headings = new Map([['E0001', 47]]);
  assert.equal(docsLine({ scheme: 'file', fsPath: file }, 'E0001', file, headings), 47);
  assert.equal(docsLine({ scheme: 'file', fsPath: '/ext/docs/../docs/diagnostics.md' }, 'E0001', file, headings), 47);
  assert.equal(docsLine({ scheme: 'file', fsPath: file }, 'E9999', file, headings), undefined);
  assert.equal(docsLine({ scheme: 'file', fsPath: file }, undefined, file, headings), undefined);
  assert.equal(docsLine({ scheme: 'file', fsPath: '/other/diagnostics.md' }, 'E0001', file, headings), undefined);
  assert.equal(docsLine({ scheme: 'https', fsPath: file }, 'E0001', file, headings), undefined);
});

test('package.json declares the settings the options read, with the server default documented', () => {
  const pkg = JSON.parse(fs.readFileSync(path.join(root, 'package.json'), 'utf8'));
  const props = pkg.contributes.configuration.properties;
  assert.equal(props['pfman.docsUrl'].type, 'string');
  assert.equal(props['pfman.docsUrl'].default, '');
  assert.deepEqual(props['pfman.maxError'].type, ['number', 'null']);
  assert.equal(props['pfman.maxError'].default, null);
  assert.equal(props['pfman.maxError'].exclusiveMinimum, 0);
  assert.match(props['pfman.maxError'].markdownDescription, /initializationOptions\.maxError/);
  assert.match(props['pfman.docsUrl'].markdownDescription, /initializationOptions\.docsUrl/);
  // every `config.get('…')` of the extension is a declared setting
  const source = fs.readFileSync(path.join(root, 'src', 'extension.ts'), 'utf8');
  const read = [...source.matchAll(/config\.get(?:<[^>]*>)?\('([^']+)'\)/g)].map((m) => `pfman.${m[1]}`);
  for (const key of ['pfman.preset', 'pfman.docsUrl', 'pfman.maxError']) assert.ok(read.includes(key), key);
  for (const key of read) assert.ok(key in props, `${key} is read but not declared`);
  // the settings table of the README lists them
  const readme = fs.readFileSync(path.join(root, 'README.md'), 'utf8');
  for (const key of ['pfman.docsUrl', 'pfman.maxError']) assert.ok(readme.includes(`| \`${key}\``), key);
});
