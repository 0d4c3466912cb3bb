// Finds the pfman-lsp binary. Kept free of the `vscode` module so that unit tests can run it
// under plain Node.
//
// Order: the `pfman.server.path` setting, then a binary bundled in the extension
// (`server/pfman-lsp`, `server/pfman-lsp.exe` on Windows), then `pfman-lsp` on PATH.
// A setting that is set but does not name an executable file is an error of its own: the
// user asked for that binary, so silently running another one would hide the mistake.

import * as fs from 'fs';
import * as os from 'os';
import * as path from 'path';

export const SERVER_NAME = 'pfman-lsp';

export type ServerSource = 'setting' | 'bundled' | 'path';

export interface DiscoveryInput {
  /** The `pfman.server.path` setting, as the user wrote it ("" or undefined when unset). */
  settingPath: string | undefined;
  /** Folder that a relative setting is resolved against (the first workspace folder). */
  workspaceFolder: string | undefined;
  /** The extension's install folder (`context.extensionPath`). */
  extensionPath: string;
  /** The PATH environment variable. */
  envPath: string | undefined;
  platform: NodeJS.Platform;
}

export interface Found {
  kind: 'found';
  path: string;
  source: ServerSource;
}

export interface BadSetting {
  kind: 'bad-setting';
  /** The setting as written. */
  setting: string;
  /** The absolute path it resolved to. */
  resolved: string;
  /** Why that path cannot be run. */
  reason: string;
}

export interface NotFound {
  kind: 'not-found';
  /** The bundled path that was checked. */
  bundledPath: string;
  /** The PATH directories that were searched. */
  pathDirs: string[];
}

export type DiscoveryResult = Found | BadSetting | NotFound;

/** Why `file` cannot be run as a program, or undefined when it can. */
export function whyNotExecutable(file: string, platform: NodeJS.Platform): string | undefined {
  let stat: fs.Stats;
  try {
    stat = fs.statSync(file);
  } catch (err) {
    const code = (err as NodeJS.ErrnoException).code;
    return code === 'ENOENT' ? 'no such file' : `cannot read it (${code ?? String(err)})`;
  }
  if (!stat.isFile()) {
    return stat.isDirectory() ? 'it is a directory, not a program' : 'it is not a regular file';
  }
  if (platform === 'win32') {
    return undefined;
  }
  try {
    fs.accessSync(file, fs.constants.X_OK);
    return undefined;
  } catch {
    return 'it is not executable (chmod +x it)';
  }
}

/** Expands a leading `~` and resolves a relative path against `base` (or the process cwd). */
export function resolveSettingPath(setting: string, base: string | undefined): string {
  let p = setting.trim();
  if (p === '~' || p.startsWith('~/') || p.startsWith('~\\')) {
    p = path.join(os.homedir(), p.slice(1));
  }
  return path.isAbsolute(p) ? path.normalize(p) : path.resolve(base ?? process.cwd(), p);
}

export function bundledServerPath(extensionPath: string, platform: NodeJS.Platform): string {
  return path.join(extensionPath, 'server', serverFileName(platform));
}

/**
 * A vsix does not always keep the executable bit of the bundled server; give it back once,
 * when the file is there and is ours to change.
 */
function makeExecutable(file: string, platform: NodeJS.Platform): void {
  if (platform === 'win32') {
    return;
  }
  try {
    const stat = fs.statSync(file);
    if (stat.isFile()) {
      fs.chmodSync(file, stat.mode | 0o755);
    }
  } catch {
    // Not ours to change, or gone: the caller reports it as not executable.
  }
}

function pathDirectories(envPath: string | undefined, platform: NodeJS.Platform): string[] {
  const delimiter = platform === 'win32' ? ';' : ':';
  return (envPath ?? '')
    .split(delimiter)
    .map((d) => d.trim().replace(/^"(.*)"$/, '$1'))
    .filter((d) => d.length > 0);
}

/**
 * The file name looked for in each PATH directory. On Windows only the `.exe` that cargo
 * builds: Node refuses to spawn a `.cmd`/`.bat` without a shell, so a wrapper script found
 * through PATHEXT could not be started anyway.
 */
function serverFileName(platform: NodeJS.Platform): string {
  return platform === 'win32' ? `${SERVER_NAME}.exe` : SERVER_NAME;
}

/** Looks for the server in the three places, in order. */
export function findServer(input: DiscoveryInput): DiscoveryResult {
  const setting = input.settingPath?.trim() ?? '';
  if (setting.length > 0) {
    const resolved = resolveSettingPath(setting, input.workspaceFolder);
    const reason = whyNotExecutable(resolved, input.platform);
    if (reason === undefined) {
      return { kind: 'found', path: resolved, source: 'setting' };
    }
    return { kind: 'bad-setting', setting, resolved, reason };
  }

  const bundled = bundledServerPath(input.extensionPath, input.platform);
  let bundledReason = whyNotExecutable(bundled, input.platform);
  if (bundledReason !== undefined && bundledReason.startsWith('it is not executable')) {
    makeExecutable(bundled, input.platform);
    bundledReason = whyNotExecutable(bundled, input.platform);
  }
  if (bundledReason === undefined) {
    return { kind: 'found', path: bundled, source: 'bundled' };
  }

  const dirs = pathDirectories(input.envPath, input.platform);
  for (const dir of dirs) {
    const candidate = path.join(dir, serverFileName(input.platform));
    if (whyNotExecutable(candidate, input.platform) === undefined) {
      return { kind: 'found', path: candidate, source: 'path' };
    }
  }
  return { kind: 'not-found', bundledPath: bundled, pathDirs: dirs };
}

/** The message shown to the user when discovery did not find a server. */
export function describeFailure(result: BadSetting | NotFound): string {
  if (result.kind === 'bad-setting') {
    const shown =
      result.resolved === result.setting ? `"${result.setting}"` : `"${result.setting}" (${result.resolved})`;
    return (
      `pfman: the setting pfman.server.path is ${shown}, but that cannot be run: ${result.reason}. ` +
      `Fix the path, or clear the setting to use the bundled server or ${SERVER_NAME} on PATH.`
    );
  }
  const dirs = result.pathDirs.length === 0 ? 'PATH is empty' : `${result.pathDirs.length} directories`;
  return (
    `pfman: no language server found. Looked in: (1) the setting pfman.server.path (not set); ` +
    `(2) the bundled binary ${result.bundledPath} (not there); ` +
    `(3) ${SERVER_NAME} on PATH (${dirs}, none has it). ` +
    `Build it with \`cargo build -p pfman-lsp\` and set pfman.server.path to the binary ` +
    `(e.g. target/debug/${SERVER_NAME}), or put ${SERVER_NAME} on PATH, then run "pfman: Restart Language Server".`
  );
}
