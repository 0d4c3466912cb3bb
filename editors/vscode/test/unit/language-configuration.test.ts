// The language configuration's regular expressions do what the README says.
import { test } from 'node:test';
import * as assert from 'node:assert/strict';
import * as fs from 'node:fs';
import * as path from 'node:path';

const root = path.resolve(__dirname, '..');
const config = JSON.parse(fs.readFileSync(path.join(root, 'language-configuration.json'), 'utf8'));
const rules = config.indentationRules;
const increase = new RegExp(rules.increaseIndentPattern);
const decrease = new RegExp(rules.decreaseIndentPattern);
const nextLine = new RegExp(rules.indentNextLinePattern);

test('comments and brackets', () => {
  assert.deepEqual(config.comments, { lineComment: '//', blockComment: ['/*', '*/'] });
  assert.deepEqual(config.brackets, [['{', '}'], ['[', ']'], ['(', ')']]);
  const closing = Object.fromEntries(config.autoClosingPairs.map((p: { open: string; close: string }) => [p.open, p.close]));
  assert.deepEqual(closing, { '{': '}', '[': ']', '(': ')', '"': '"', '/*': ' */' });
  const surround = config.surroundingPairs.map((p: string[]) => p.join(''));
  for (const pair of ['{}', '[]', '()', '""']) assert.ok(surround.includes(pair), pair);
});

test('indent after an opening brace or parenthesis, not after a closed one', () => {
  for (const line of ['surface plastic(float Ka) {', '    illuminance (px_rc_p) {', 'float f(float a,', '  x = {']) {
    assert.ok(increase.test(line), line);
  }
  for (const line of ['    x = {1, 2, 3};', '  // a { in a comment', '  if (x) { y; }', '  return f(x);']) {
    assert.ok(!increase.test(line), line);
  }
});

test('outdent on a closing brace', () => {
  for (const line of ['}', '    } until (done);', '  ]', ')']) assert.ok(decrease.test(line), line);
  for (const line of ['  x = 1;', '  a[1] = 2;']) assert.ok(!decrease.test(line), line);
});

test('indent the single statement after if/else/loops/shading statements', () => {
  for (const line of ['    if (x > 1)', '    else', '    do', '    while (i < 3)', '    illuminate (from)', '    solar () // ambient']) {
    assert.ok(nextLine.test(line), line);
  }
  for (const line of ['    if (x > 1) return 1;', '    else x = 0;', '    done = 1;']) assert.ok(!nextLine.test(line), line);
});

test('words include Einstein indices and whole numbers', () => {
  const words = 'a = $1 * 1e-3 + .5 + px_rc_n[$12] + 2.;'.match(new RegExp(config.wordPattern, 'g'));
  assert.deepEqual(words, ['a', '$1', '1e-3', '.5', 'px_rc_n', '$12', '2.']);
});
