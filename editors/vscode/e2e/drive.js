#!/usr/bin/env node
// Drives the pfman extension in a running code-server workbench with headless Debian chromium.
//
// It opens FILE from WORKSPACE, reports whether the editor is in the pfman language and how
// many distinct token colours the grammar produced, optionally runs commands from the
// Command Palette (e.g. "pfman: Restart Language Server"), optionally hovers a word (and saves
// SCREENSHOT-hover.png), opens the Problems panel, waits for it to list the expected
// diagnostic codes, and saves SCREENSHOT.
//
// Usage:
//   node drive.js --url http://127.0.0.1:18080 --workspace /abs/ws --file shader.pf \
//     --screenshot shot.png [--expect-code E0001]... [--expect-language pfman] \
//     [--min-colours 5] [--run-command TITLE]... [--hover WORD --expect-hover TEXT]... \
//     [--timeout 90] [--chromium PATH]
//
// Exit status: 0 when every expectation held, 1 when one failed (the reason is printed),
// 2 on bad arguments. Needs `npm ci` in this folder (puppeteer-core; no browser download).

'use strict';

const puppeteer = require('puppeteer-core');

function usage(message) {
  console.error(`drive.js: ${message}`);
  console.error(
    'usage: node drive.js --url URL --workspace DIR --file NAME --screenshot PNG ' +
      '[--expect-code CODE]... [--expect-language ID] [--min-colours N] [--run-command TITLE]... ' +
      '[--hover WORD] [--expect-hover TEXT]... [--timeout SECONDS] [--chromium PATH]',
  );
  process.exit(2);
}

function parseArgs(argv) {
  const opts = { expectCode: [], expectHover: [], runCommand: [], timeout: 90, chromium: '/usr/bin/chromium', minColours: 0 };
  const repeatable = { '--expect-code': 'expectCode', '--expect-hover': 'expectHover', '--run-command': 'runCommand' };
  const single = {
    '--url': 'url',
    '--workspace': 'workspace',
    '--file': 'file',
    '--screenshot': 'screenshot',
    '--expect-language': 'expectLanguage',
    '--hover': 'hover',
    '--timeout': 'timeout',
    '--chromium': 'chromium',
    '--min-colours': 'minColours',
  };
  for (let i = 0; i < argv.length; i++) {
    const flag = argv[i];
    const value = argv[i + 1];
    if (!(flag in repeatable) && !(flag in single)) usage(`unknown argument ${JSON.stringify(flag)}`);
    if (value === undefined) usage(`${flag} needs a value`);
    i++;
    if (flag in repeatable) opts[repeatable[flag]].push(value);
    else opts[single[flag]] = value;
  }
  for (const required of ['url', 'workspace', 'file', 'screenshot']) {
    if (!opts[required]) usage(`--${required} is required`);
  }
  for (const numeric of ['timeout', 'minColours']) {
    const n = Number(opts[numeric]);
    if (!Number.isFinite(n) || n < 0) usage(`--${numeric} must be a non-negative number, got ${opts[numeric]}`);
    opts[numeric] = n;
  }
  if (opts.expectHover.length > 0 && !opts.hover) usage('--expect-hover needs --hover WORD');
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
  return page.$eval('.tabs-container .tab.active', (el) => el.getAttribute('aria-label') || el.textContent || '').catch(
    () => '',
  );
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
  let opened = await waitFor(5, async () => (await activeTabName(page)).includes(fileName));
  if (!opened) {
    await chord(page, ['Control'], 'KeyP');
    await page.waitForSelector('.quick-input-widget input', { visible: true, timeout: 10000 });
    await page.keyboard.type(fileName, { delay: 20 });
    await sleep(1500);
    await page.keyboard.press('Enter');
    opened = await waitFor(timeout, async () => (await activeTabName(page)).includes(fileName));
  }
  return opened;
}

async function editorFacts(page) {
  return page.evaluate(() => {
    const spans = [...document.querySelectorAll('.editor-instance .monaco-editor .view-lines span[class^="mtk"]')];
    const colours = new Set(spans.map((s) => getComputedStyle(s).color));
    const mode = document.querySelector('.statusbar-item[id="status.editor.mode"]');
    return {
      tokenSpans: spans.length,
      colours: colours.size,
      language: mode ? (mode.textContent || '').trim() : '',
      firstLine: (document.querySelector('.editor-instance .view-line') || {}).textContent || '',
    };
  });
}

async function hoverWord(page, word, seconds) {
  const box = await page.evaluate((w) => {
    for (const span of document.querySelectorAll('.editor-instance .monaco-editor .view-lines span[class^="mtk"]')) {
      const text = span.textContent || '';
      const at = text.search(new RegExp(`(^|[^A-Za-z0-9_])${w.replace(/[$]/g, '\\$')}([^A-Za-z0-9_]|$)`));
      if (at < 0) continue;
      const r = span.getBoundingClientRect();
      const offset = text.indexOf(w, at);
      const charWidth = r.width / Math.max(text.length, 1);
      return { x: r.left + charWidth * (offset + w.length / 2), y: r.top + r.height / 2 };
    }
    return null;
  }, word);
  if (!box) return { found: false, text: '' };
  const under = await page.evaluate(({ x, y }) => {
    const e = document.elementFromPoint(x, y);
    return e ? `${e.tagName}.${e.className} ${JSON.stringify(e.textContent)}` : 'nothing';
  }, box);
  console.log(`hover at ${JSON.stringify(box)} over ${under}`);
  // Click into the word first: the editor ignores a synthetic mouse move that is its first
  // mouse event. Then move over the word (the editor waits for its hover delay).
  await page.mouse.click(box.x, box.y);
  await sleep(300);
  await page.mouse.move(box.x + 1, box.y);
  await sleep(300);
  await page.mouse.move(box.x + 2, box.y + 1);
  const visibleHover = () =>
    page.$$eval('.monaco-hover', (els) =>
      els
        .filter((e) => !e.classList.contains('hidden') && (e.textContent || '').trim().length > 0)
        .map((e) => e.innerText || e.textContent || '')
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
 * The Problems panel's rows. The accessible label has the message and position but not the
 * code; the visible text has the code (`pfman(E0001)`): keep both.
 */
/** Runs a command by its title from the Command Palette; false when the palette lacks it. */
async function runCommand(page, title) {
  await page.keyboard.press('F1');
  await page.waitForSelector('.quick-input-widget input', { visible: true, timeout: 10000 });
  await page.keyboard.type(title, { delay: 10 });
  const listed = await waitFor(10, () =>
    page
      .$$eval('.quick-input-list .monaco-list-row', (els) => els.map((e) => e.getAttribute('aria-label') || ''))
      .then((labels) => labels.some((l) => l.startsWith(title)))
      .catch(() => false),
  );
  if (!listed) {
    await page.keyboard.press('Escape');
    return false;
  }
  await page.keyboard.press('Enter');
  return true;
}

async function problems(page) {
  return page.$$eval('.markers-panel .monaco-list-row', (els) =>
    els.map((e) => {
      const text = (e.innerText || e.textContent || '').replace(/\s+/g, ' ').trim();
      const label = (e.getAttribute('aria-label') || '').trim();
      return label && label !== text ? `${text} | ${label}` : text;
    }),
  );
}

async function main() {
  const opts = parseArgs(process.argv.slice(2));
  const failures = [];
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

    if (!(await openFile(page, opts.file, opts.timeout))) {
      failures.push(`could not open ${opts.file} (active tab: ${JSON.stringify(await activeTabName(page))})`);
    } else {
      console.log(`opened ${opts.file}`);
      // The grammar and the extension load after the editor appears; let tokenization settle.
      // Wait until two polls a second apart agree (and meet the expectations).
      let previous = '';
      const facts = await waitFor(
        20,
        async () => {
          const f = await editorFacts(page);
          const key = JSON.stringify(f);
          const stable = key === previous;
          previous = key;
          const languageOk = !opts.expectLanguage || f.language.toLowerCase() === opts.expectLanguage.toLowerCase();
          return stable && languageOk && f.colours >= Math.max(opts.minColours, 1) ? f : null;
        },
        1000,
      );
      const f = facts || (await editorFacts(page));
      console.log(`EDITOR ${JSON.stringify(f)}`);
      if (opts.expectLanguage && f.language.toLowerCase() !== opts.expectLanguage.toLowerCase()) {
        failures.push(`editor language is ${JSON.stringify(f.language)}, expected ${JSON.stringify(opts.expectLanguage)}`);
      }
      if (f.colours < opts.minColours) {
        failures.push(`only ${f.colours} distinct token colours, expected at least ${opts.minColours}`);
      }

      for (const title of opts.runCommand) {
        const ran = await runCommand(page, title);
        console.log(`COMMAND ${JSON.stringify(title)} ${ran ? 'ran' : 'not in the Command Palette'}`);
        if (!ran) failures.push(`the Command Palette has no command ${JSON.stringify(title)}`);
        await sleep(3000);
      }

      if (opts.hover) {
        const h = await hoverWord(page, opts.hover, Math.min(opts.timeout, 30));
        console.log(`HOVER ${JSON.stringify(opts.hover)} ${JSON.stringify(h.text)}`);
        const hoverShot = opts.screenshot.replace(/(\.png)?$/i, '-hover.png');
        await page.screenshot({ path: hoverShot });
        console.log(`screenshot ${hoverShot}`);
        if (!h.found) failures.push(`word ${JSON.stringify(opts.hover)} is not visible in the editor`);
        for (const want of opts.expectHover) {
          if (!h.text.includes(want)) failures.push(`hover over ${opts.hover} does not contain ${JSON.stringify(want)}`);
        }
        await page.mouse.move(5, 5);
        await page.keyboard.press('Escape');
      }
    }

    await chord(page, ['Control', 'Shift'], 'KeyM'); // View: Problems
    await waitFor(10, () => page.$('.markers-panel'));
    const wanted = opts.expectCode;
    const rows = await waitFor(wanted.length > 0 ? opts.timeout : 3, async () => {
      const r = await problems(page);
      return wanted.every((code) => r.some((row) => row.includes(code))) && (wanted.length > 0 || r.length > 0)
        ? r
        : null;
    });
    const listed = rows || (await problems(page));
    console.log(`PROBLEMS ${JSON.stringify(listed, null, 1)}`);
    for (const code of wanted) {
      if (!listed.some((row) => row.includes(code))) failures.push(`the Problems panel does not list ${code}`);
    }
    await sleep(500);
    await page.screenshot({ path: opts.screenshot });
    console.log(`screenshot ${opts.screenshot}`);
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
