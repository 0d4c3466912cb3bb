// What the extension tells pfman-lsp when it starts it (`initializationOptions`), from the
// settings, and where diagnostic codes link to. Kept free of the `vscode` module so that
// unit tests can run it under plain Node.
//
// - `preset`: the machine the pixel-memory check (E0601) uses (`pfman.preset`).
// - `docsUrl`: the URL of pfman's docs folder; the server then gives each diagnostic a
//   `codeDescription` link to `<docsUrl>/diagnostics.md#<anchor>`, which VS Code shows as
//   a link on the code. `pfman.docsUrl`, or when that is empty the copy of
//   docs/diagnostics.md bundled in the extension (`docs/diagnostics.md`).
// - `maxError`: the error bound of automatic `fixed` formats, absolute, in the output's
//   units (`pfman.maxError`, as `--max-error`); left out when the setting is empty, so the
//   server uses its default (half a step of the image's bit depth).

import * as fs from 'fs';
import * as path from 'path';
import { pathToFileURL } from 'url';

export const PRESETS = ['pixelflow', 'pxpl5'] as const;

/** The settings that make up the options, as `vscode.workspace.getConfiguration` returns them. */
export interface OptionSettings {
  preset: unknown;
  docsUrl: unknown;
  maxError: unknown;
}

export interface InitOptions {
  preset: string;
  docsUrl?: string;
  maxError?: number;
}

export interface Options {
  options: InitOptions;
  /** One sentence for each setting that could not be used (it is left out instead). */
  problems: string[];
}

/** The bundled copy of docs/diagnostics.md (copied there by scripts/build.mjs). */
export function bundledDocsFile(extensionPath: string): string {
  return path.join(extensionPath, 'docs', 'diagnostics.md');
}

/** The `file:` URL of the bundled docs folder, or undefined when the extension has none. */
export function bundledDocsUrl(extensionPath: string): string | undefined {
  const file = bundledDocsFile(extensionPath);
  return fs.existsSync(file) ? pathToFileURL(path.dirname(file)).href : undefined;
}

/** The initialization options for the settings; `bundledDocs` is [`bundledDocsUrl`]'s answer. */
export function initializationOptions(settings: OptionSettings, bundledDocs: string | undefined): Options {
  const problems: string[] = [];
  const options: InitOptions = { preset: 'pixelflow' };

  if (typeof settings.preset === 'string' && settings.preset.trim() !== '') {
    // An unknown name is passed on: the server warns about it and uses pixelflow.
    options.preset = settings.preset.trim();
  }

  const docs = typeof settings.docsUrl === 'string' ? settings.docsUrl.trim() : '';
  if (docs === '') {
    if (bundledDocs !== undefined) options.docsUrl = bundledDocs;
  } else if (isAbsoluteUrl(docs)) {
    options.docsUrl = docs.replace(/\/+$/, '');
  } else {
    problems.push(
      `the setting pfman.docsUrl is ${JSON.stringify(docs)}, which is not an absolute URL ` +
        `(like https://example.org/pfman/docs); diagnostic codes link to the bundled docs instead`,
    );
    if (bundledDocs !== undefined) options.docsUrl = bundledDocs;
  }

  const max = settings.maxError;
  if (max !== undefined && max !== null && max !== '') {
    if (typeof max === 'number' && Number.isFinite(max) && max > 0) {
      options.maxError = max;
    } else {
      problems.push(
        `the setting pfman.maxError is ${JSON.stringify(max)}, but it must be a positive number ` +
          `(the absolute error bound of automatic fixed formats, e.g. 0.001); the server's default ` +
          `(half a step of the image's bit depth) applies`,
      );
    }
  }
  return { options, problems };
}

function isAbsoluteUrl(text: string): boolean {
  try {
    const u = new URL(text);
    return u.protocol.length > 1 && !/\s/.test(text);
  } catch {
    return false;
  }
}

/**
 * The 1-based line of each code's heading (`### E0001: …`) in docs/diagnostics.md, so a
 * link into the bundled file can open at that line (VS Code opens a `file:` link at
 * `#L<line>`, but ignores a heading anchor).
 */
export function headingLines(markdown: string): Map<string, number> {
  const lines = new Map<string, number>();
  markdown.split(/\r?\n/).forEach((line, i) => {
    const m = /^###\s+([A-Z]\d{4})\s*:/.exec(line);
    if (m && !lines.has(m[1])) lines.set(m[1], i + 1);
  });
  return lines;
}

/**
 * The line to open a diagnostic's code link at: when the link (`target`, as a parsed URI)
 * is the bundled docs/diagnostics.md (`bundledFile`), the line of the code's heading;
 * otherwise (another site's docs, a code without a heading) undefined, and the link is
 * kept as the server sent it.
 */
export function docsLine(
  target: { scheme: string; fsPath: string },
  code: string | undefined,
  bundledFile: string,
  headings: Map<string, number>,
): number | undefined {
  if (code === undefined || target.scheme !== 'file') return undefined;
  if (path.resolve(target.fsPath) !== path.resolve(bundledFile)) return undefined;
  return headings.get(code);
}
