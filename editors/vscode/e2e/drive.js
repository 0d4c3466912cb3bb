#!/usr/bin/env node
// Drives the pfman extension in a running code-server workbench with headless Debian chromium,
// and checks what the workbench shows.
//
// The arguments after --url and --workspace are steps, run in the order given; each check
// that fails is printed as a `FAIL` line and makes the exit status 1:
//
//   --open FILE             open FILE of the workspace (explorer, else Quick Open) and wait
//                           until its colours settle; prints EDITOR {...}
//   --expect-language NAME  the status bar's language mode of the active editor is NAME
//   --min-colours N         the active editor shows at least N distinct token colours
//   --run-command TITLE     run TITLE from the Command Palette (missing: a failure)
//   --hover WORD            hover WORD in the active editor; prints HOVER "..."
//   --expect-hover TEXT     the last hover's text contains TEXT
//   --expect-problem F:CODE the Problems panel lists CODE under the file F (waits for it)
//   --click-code CODE       click the link of CODE in the Problems panel: the bundled
//                           docs/diagnostics.md opens at the line of the code's heading
//   --format                run Format Document on the active editor, then save it
//   --expect-formatted PATH the active editor shows, and its file on disk holds, PATH's text
//   --goto WORD             put the cursor in WORD and run Go to Definition (F12)
//   --expect-tab NAME       the active tab becomes NAME
//   --expect-line N         the cursor is on line N (the status bar's "Ln N")
//   --screenshot PNG        save a screenshot of the workbench now
//
// Usage:
//   node drive.js --url http://127.0.0.1:18080 --workspace /abs/ws [--timeout 90]
//     [--chromium PATH] [--docs PATH_TO_diagnostics.md] STEP...
//
// Exit status: 0 when every check held, 1 when one failed (the reason is printed), 2 on
// bad arguments. Needs `npm ci` in this folder (puppeteer-core; no browser download).

'use strict';

const fs = require('fs');
const path = require('path');
const puppeteer = require('puppeteer-core');

const STEPS = {
  '--open': 'value',
  '--expect-language': 'value',
  '--min-colours': 'number',
  '--run-command': 'value',
  '--hover': 'value',
  '--expect-hover': 'value',
  '--expect-problem': 'value',
  '--click-code': 'value',
  '--format': 'flag',
  '--expect-formatted': 'value',
  '--goto': 'value',
  '--expect-tab': 'value',
  '--expect-line': 'number',
  '--screenshot': 'value',
};

function usage(message) {
  console.error(`drive.js: ${message}`);
  console.error(
    'usage: node drive.js --url URL --workspace DIR [--timeout SECONDS] [--chromium PATH] ' +
      '[--docs diagnostics.md] STEP...   (steps: ' +
      Object.keys(STEPS).join(' ') +
      '; see the comment at the top of drive.js)',
  );
  process.exit(2);
}

function parseArgs(argv) {
  const opts = {
    timeout: 90,
    chromium: '/usr/bin/chromium',
    docs: path.join(__dirname, '..', '..', '..', 'docs', 'diagnostics.md'),
    steps: [],
  };
  const settings = { '--url': 'url', '--workspace': 'workspace', '--timeout': 'timeout', '--chromium': 'chromium', '--docs': 'docs' };
  for (let i = 0; i < argv.length; i++) {
    const flag = argv[i];
    if (flag in settings) {
      const value = argv[++i];
      if (value === undefined) usage(`${flag} needs a value`);
      opts[settings[flag]] = value;
    } else if (flag in STEPS) {
      if (STEPS[flag] === 'flag') {
        opts.steps.push({ step: flag });
        continue;
      }
      const value = argv[++i];
      if (value === undefined) usage(`${flag} needs a value`);
      if (STEPS[flag] === 'number' && !(Number.isFinite(Number(value)) && Number(value) >= 0)) {
        usage(`${flag} needs a non-negative number, got ${JSON.stringify(value)}`);
      }
      opts.steps.push({ step: flag, value: STEPS[flag] === 'number' ? Number(value) : value });
    } else {
      usage(`unknown argument ${JSON.stringify(flag)}`);
    }
  }
  for (const required of ['url', 'workspace']) {
    if (!opts[required]) usage(`--${required} is required`);
  }
  const t = Number(opts.timeout);
  if (!Number.isFinite(t) || t <= 0) usage(`--timeout must be a positive number, got ${opts.timeout}`);
  opts.timeout = t;
  if (opts.steps.length === 0) usage('no steps: give at least one (e.g. --open shader.pf)');
  for (const { step, value } of opts.steps) {
    if (step === '--expect-problem' && !/^[^:]+:[A-Z]\d{4}$/.test(value)) {
      usage(`--expect-problem needs FILE:CODE (e.g. errors.pf:E0001), got ${JSON.stringify(value)}`);
    }
    if (step === '--expect-formatted' && !fs.existsSync(value)) usage(`--expect-formatted ${value}: no such file`);
  }
  return opts;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/** Polls `probe` until it returns a truthy value or `seconds` pass; returns the last value. */
async function waitFor(seconds, probe, intervalMs = 500) {
  const deadline = Date.now() + seconds * 1000;
  let last;
  for (;;) {
    last = await probe();
    if (last || Date.now() > deadline) return last;
    await sleep(intervalMs);
  }
}

async function chord(page, modifiers, key) {
  for (const m of modifiers) await page.keyboard.down(m);
  await page.keyboard.press(key);
  for (const m of [...modifiers].reverse()) await page.keyboard.up(m);
}

async function activeTabName(page) {
  return page
    .$eval('.editor-group-container.active .tabs-container .tab.active', (el) => el.getAttribute('aria-label') || el.textContent || '')
    .catch(() => page.$eval('.tabs-container .tab.active', (el) => el.getAttribute('aria-label') || el.textContent || ''))
    .catch(() => '');
}

/** The tab's file name: its label up to the first comma or space ("fixed.pf, preview"). */
function tabFile(label) {
  return label.trim().split(/[,\s]/)[0];
}

/** Opens the file through the explorer, falling back to Quick Open (Ctrl+P). */
async function openFile(page, fileName, timeout) {
  const rows = await page.$$('.explorer-folders-view .monaco-list-row');
  for (const row of rows) {
    const label = await row.evaluate((e) => e.getAttribute('aria-label') || e.textContent || '');
    if (label.split(/[\s/\\]/).includes(fileName) || label.trim() === fileName) {
      await row.click();
      break;
    }
  }
  let opened = await waitFor(5, async () => tabFile(await activeTabName(page)) === fileName);
  if (!opened) {
    await chord(page, ['Control'], 'KeyP');
    await page.waitForSelector('.quick-input-widget input', { visible: true, timeout: 10000 });
    await page.keyboard.type(fileName, { delay: 20 });
    await sleep(1500);
    await page.keyboard.press('Enter');
    opened = await waitFor(timeout, async () => tabFile(await activeTabName(page)) === fileName);
  }
  return opened;
}

async function editorFacts(page) {
  return page.evaluate(() => {
    const editor = document.querySelector('.editor-group-container.active .monaco-editor') || document;
    const spans = [...editor.querySelectorAll('.view-lines span[class^="mtk"]')];
    const colours = new Set(spans.map((s) => getComputedStyle(s).color));
    const mode = document.querySelector('.statusbar-item[id="status.editor.mode"]');
    return {
      tokenSpans: spans.length,
      colours: colours.size,
      language: mode ? (mode.textContent || '').trim() : '',
      firstLine: (editor.querySelector('.view-line') || {}).textContent || '',
    };
  });
}

/** The active editor's visible lines, top to bottom (the view draws them in any order). */
async function visibleLines(page) {
  return page.evaluate(() => {
    const editor = document.querySelector('.editor-group-container.active .monaco-editor');
    if (!editor) return [];
    return [...editor.querySelectorAll('.view-lines .view-line')]
      .map((l) => ({ top: parseFloat(l.style.top || '0'), text: (l.textContent || '').replace(/\u00a0/g, ' ') }))
      .sort((a, b) => a.top - b.top)
      .map((l) => l.text);
  });
}

/** The cursor's line from the status bar ("Ln 3, Col 9"), or undefined. */
async function cursorLine(page) {
  const text = await page
    .$eval('.statusbar-item[id="status.editor.selection"]', (e) => e.textContent || '')
    .catch(() => '');
  const m = /Ln (\d+)/.exec(text);
  return m ? Number(m[1]) : undefined;
}

/** The centre of WORD's first whole-word occurrence in the active editor's visible text. */
async function wordBox(page, word) {
  return page.evaluate((w) => {
    const editor = document.querySelector('.editor-group-container.active .monaco-editor') || document;
    const escaped = w.replace(/[.*+?^${}()|[\]\\]/g, '\\$&');
    const lines = [...editor.querySelectorAll('.view-lines .view-line')].sort(
      (a, b) => parseFloat(a.style.top || '0') - parseFloat(b.style.top || '0'),
    );
    for (const line of lines) {
      for (const span of line.querySelectorAll('span[class^="mtk"]')) {
        const text = span.textContent || '';
        const m = new RegExp(`(^|[^A-Za-z0-9_])(${escaped})([^A-Za-z0-9_]|$)`).exec(text);
        if (!m) continue;
        const r = span.getBoundingClientRect();
        const offset = m.index + m[1].length;
        const charWidth = r.width / Math.max(text.length, 1);
        return { x: r.left + charWidth * (offset + w.length / 2), y: r.top + r.height / 2 };
      }
    }
    return null;
  }, word);
}

async function hoverWord(page, word, seconds) {
  const box = await wordBox(page, word);
  if (!box) return { found: false, text: '' };
  // Click into the word first: the editor ignores a synthetic mouse move that is its first
  // mouse event. Then move over the word (the editor waits for its hover delay).
  await page.mouse.click(box.x, box.y);
  await sleep(300);
  await page.mouse.move(box.x + 1, box.y);
  await sleep(300);
  await page.mouse.move(box.x + 2, box.y + 1);
  // the hover shows "Loading..." until the server answers
  const visibleHover = () =>
    page.$$eval('.monaco-hover', (els) =>
      els
        .filter((e) => !e.classList.contains('hidden') && (e.textContent || '').trim().length > 0)
        .map((e) => e.innerText || e.textContent || '')
        .filter((t) => !/^\s*Loading\.\.\.\s*$/.test(t))
        .join('\n'),
    );
  let text = await waitFor(Math.min(seconds, 8), visibleHover);
  if (!text) {
    // Fall back to "Show or Focus Hover" (Ctrl+K Ctrl+I) at the cursor.
    await chord(page, ['Control'], 'KeyK');
    await chord(page, ['Control'], 'KeyI');
    text = await waitFor(seconds, visibleHover);
  }
  return { found: true, text: text || '' };
}

/**
 * Runs a command by its title from the Command Palette: the row whose label is the title
 * (not one that only starts with it, like "Format Document With..."); false when the
 * palette lacks it.
 */
async function runCommand(page, title) {
  await page.keyboard.press('F1');
  await page.waitForSelector('.quick-input-widget input', { visible: true, timeout: 10000 });
  await page.keyboard.type(title, { delay: 10 });
  const exact = (label) => label === title || label.startsWith(`${title},`);
  const index = await waitFor(10, () =>
    page
      .$$eval('.quick-input-list .monaco-list-row', (els) => els.map((e) => (e.getAttribute('aria-label') || '').trim()))
      .then((labels) => {
        const i = labels.findIndex(exact);
        return i >= 0 ? i + 1 : 0;
      })
      .catch(() => 0),
  );
  if (!index) {
    await page.keyboard.press('Escape');
    return false;
  }
  for (let i = 1; i < index; i++) await page.keyboard.press('ArrowDown');
  await page.keyboard.press('Enter');
  return true;
}

/** The Problems panel's rows, each with the file it is listed under. */
async function problems(page) {
  return page.$$eval('.markers-panel .monaco-list-row', (els) => {
    let file = '';
    return els.map((e) => {
      const text = (e.innerText || e.textContent || '').replace(/\s+/g, ' ').trim();
      const label = (e.getAttribute('aria-label') || '').trim();
      const header = /^(.+?) \d+ \| \d+ problems? in file /.exec(`${text} | ${label}`);
      if (header) file = header[1].trim();
      return { file, header: Boolean(header), text: label && label !== text ? `${text} | ${label}` : text };
    });
  });
}

async function showProblems(page) {
  if (!(await page.$('.markers-panel'))) {
    await chord(page, ['Control', 'Shift'], 'KeyM'); // View: Problems
    await waitFor(10, () => page.$('.markers-panel'));
  }
}

/** The 1-based line of `### CODE:` in the docs file. */
function headingLine(docs, code) {
  const lines = fs.readFileSync(docs, 'utf8').split('\n');
  const i = lines.findIndex((l) => l.startsWith(`### ${code}:`));
  return i < 0 ? undefined : i + 1;
}

async function main() {
  const opts = parseArgs(process.argv.slice(2));
  const failures = [];
  const fail = (why) => {
    console.log(`  FAIL ${why}`);
    failures.push(why);
  };
  const browser = await puppeteer.launch({
    executablePath: opts.chromium,
    headless: true,
    args: [
      '--no-sandbox',
      '--disable-gpu',
      '--window-size=1400,900',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
      '--no-first-run',
    ],
  });
  try {
    const page = await browser.newPage();
    await page.setViewport({ width: 1400, height: 900 });
    const target = `${opts.url.replace(/\/$/, '')}/?folder=${encodeURIComponent(opts.workspace)}`;
    console.log(`open ${target}`);
    await page.goto(target, { waitUntil: 'domcontentloaded', timeout: opts.timeout * 1000 });
    await page.waitForSelector('.monaco-workbench', { timeout: opts.timeout * 1000 });
    await waitFor(30, () => page.$('.explorer-folders-view .monaco-list-row'));

    let file; // the file of the active editor
    let hover = '';
    for (const { step, value } of opts.steps) {
      console.log(`STEP ${step}${value === undefined ? '' : ` ${JSON.stringify(value)}`}`);
      switch (step) {
        case '--open': {
          if (!(await openFile(page, value, opts.timeout))) {
            fail(`could not open ${value} (active tab: ${JSON.stringify(await activeTabName(page))})`);
            break;
          }
          file = value;
          // The grammar and the extension load after the editor appears: wait until two
          // polls a second apart agree.
          let previous = '';
          const f =
            (await waitFor(
              20,
              async () => {
                const facts = await editorFacts(page);
                const key = JSON.stringify(facts);
                const stable = key === previous && facts.colours > 1;
                previous = key;
                return stable ? facts : null;
              },
              1000,
            )) || (await editorFacts(page));
          console.log(`  EDITOR ${JSON.stringify(f)}`);
          break;
        }
        case '--expect-language': {
          const f = await editorFacts(page);
          if (f.language.toLowerCase() !== value.toLowerCase()) {
            fail(`the language of ${file} is ${JSON.stringify(f.language)}, expected ${JSON.stringify(value)}`);
          }
          break;
        }
        case '--min-colours': {
          const f = await editorFacts(page);
          if (f.colours < value) fail(`${file} shows ${f.colours} distinct token colours, expected at least ${value}`);
          break;
        }
        case '--run-command': {
          const ran = await runCommand(page, value);
          console.log(`  COMMAND ${JSON.stringify(value)} ${ran ? 'ran' : 'not in the Command Palette'}`);
          if (!ran) fail(`the Command Palette has no command ${JSON.stringify(value)}`);
          await sleep(3000);
          break;
        }
        case '--hover': {
          const h = await hoverWord(page, value, Math.min(opts.timeout, 30));
          hover = h.text;
          console.log(`  HOVER ${JSON.stringify(hover)}`);
          if (!h.found) fail(`the word ${JSON.stringify(value)} is not visible in ${file}`);
          break;
        }
        case '--expect-hover':
          if (!hover.includes(value)) fail(`the hover does not contain ${JSON.stringify(value)}: ${JSON.stringify(hover)}`);
          break;
        case '--expect-problem': {
          await page.mouse.move(5, 5);
          await page.keyboard.press('Escape');
          await showProblems(page);
          const [where, code] = value.split(':');
          const has = (rows) => rows.some((r) => !r.header && r.file === where && r.text.includes(code));
          const rows = (await waitFor(opts.timeout, async () => {
            const r = await problems(page);
            return has(r) ? r : null;
          })) || (await problems(page));
          console.log(`  PROBLEMS ${JSON.stringify(rows.map((r) => `${r.file}: ${r.text.split(' | ')[0]}`), null, 1)}`);
          if (!has(rows)) fail(`the Problems panel does not list ${code} under ${where}`);
          break;
        }
        case '--click-code': {
          await showProblems(page);
          // the list redraws itself: find the link and click where it is, in one go
          const link = await waitFor(opts.timeout, () =>
            page.evaluate((code) => {
              for (const a of document.querySelectorAll('.markers-panel .monaco-list-row a, .markers-panel .monaco-list-row .monaco-link')) {
                if ((a.textContent || '').trim() !== code) continue;
                const r = a.getBoundingClientRect();
                if (r.width > 0) return { x: r.left + r.width / 2, y: r.top + r.height / 2, tag: a.tagName, href: a.getAttribute('href') || a.title || '' };
              }
              return null;
            }, value),
          );
          if (!link) {
            fail(`the Problems panel shows no link on ${value} (no codeDescription: is docsUrl sent?)`);
            break;
          }
          console.log(`  LINK ${JSON.stringify(link)}`);
          await page.mouse.click(link.x, link.y);
          const want = headingLine(opts.docs, value);
          const opened = await waitFor(opts.timeout, async () => tabFile(await activeTabName(page)) === 'diagnostics.md');
          await sleep(1000);
          const line = await cursorLine(page);
          console.log(`  LINK ${value} opened ${JSON.stringify(await activeTabName(page))} at line ${line} (heading at ${want})`);
          if (!opened) fail(`the link on ${value} did not open diagnostics.md`);
          else if (want === undefined) fail(`${opts.docs} has no heading for ${value}`);
          else if (line !== want) fail(`diagnostics.md opened at line ${line}, not at ${value}'s heading (line ${want})`);
          file = 'diagnostics.md';
          break;
        }
        case '--format': {
          const before = (await visibleLines(page)).join('\n');
          // Focus the editor's text, then Format Document, then File: Save.
          const box = await page.$eval('.editor-group-container.active .monaco-editor .view-lines', (e) => {
            const r = e.getBoundingClientRect();
            return { x: r.left + 5, y: r.top + 5 };
          });
          await page.mouse.click(box.x, box.y);
          if (!(await runCommand(page, 'Format Document'))) {
            fail('the Command Palette has no "Format Document"');
            break;
          }
          const changed = await waitFor(opts.timeout, async () => (await visibleLines(page)).join('\n') !== before);
          if (!changed) fail(`Format Document did not change ${file}`);
          await sleep(500);
          await chord(page, ['Control'], 'KeyS');
          await sleep(1500);
          break;
        }
        case '--expect-formatted': {
          const want = fs.readFileSync(value, 'utf8');
          const wantLines = want.replace(/\n$/, '').split('\n');
          const shown = await visibleLines(page);
          // the view shows an empty last line after the final newline
          while (shown.length > wantLines.length && shown[shown.length - 1] === '') shown.pop();
          console.log(`  SHOWN ${JSON.stringify(shown, null, 1)}`);
          if (shown.join('\n') !== wantLines.join('\n')) {
            fail(`${file} shows other text than ${value}`);
          }
          const onDisk = path.join(opts.workspace, file);
          const saved = (await waitFor(10, () => fs.readFileSync(onDisk, 'utf8') === want)) ? want : fs.readFileSync(onDisk, 'utf8');
          if (saved !== want) fail(`${onDisk} holds other text than ${value} after saving:\n${saved}`);
          break;
        }
        case '--goto': {
          const box = await wordBox(page, value);
          if (!box) {
            fail(`the word ${JSON.stringify(value)} is not visible in ${file}`);
            break;
          }
          await page.mouse.click(box.x, box.y);
          await sleep(500);
          await page.keyboard.press('F12');
          break;
        }
        case '--expect-tab': {
          const ok = await waitFor(opts.timeout, async () => tabFile(await activeTabName(page)) === value);
          const shown = await activeTabName(page);
          console.log(`  TAB ${JSON.stringify(shown)}`);
          if (!ok) fail(`the active tab is ${JSON.stringify(shown)}, expected ${value}`);
          else file = value;
          break;
        }
        case '--expect-line': {
          const ok = await waitFor(10, async () => (await cursorLine(page)) === value);
          const line = await cursorLine(page);
          console.log(`  LINE ${line}`);
          if (!ok) fail(`the cursor is on line ${line} of ${file}, expected ${value}`);
          break;
        }
        case '--screenshot':
          await sleep(500);
          await page.screenshot({ path: value });
          console.log(`  screenshot ${value}`);
          break;
        default:
          throw new Error(`unhandled step ${step}`);
      }
    }
  } finally {
    await browser.close();
  }
  if (failures.length > 0) {
    for (const f of failures) console.error(`FAIL ${f}`);
    process.exit(1);
  }
  console.log('OK');
}

main().catch((err) => {
  console.error(`FAIL ${err && err.stack ? err.stack : err}`);
  process.exit(1);
});
