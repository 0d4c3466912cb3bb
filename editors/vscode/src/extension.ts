// The pfman extension: starts `pfman-lsp` over stdio for `.pf` shaders and `.rib` scenes and restarts it on demand.
// Highlighting (syntaxes/) and editing rules (language-configuration.json) are declarative
// and work without a server.

import * as vscode from 'vscode';
import {
  LanguageClient,
  LanguageClientOptions,
  RevealOutputChannelOn,
  ServerOptions,
  State,
  TransportKind,
  vsdiag,
} from 'vscode-languageclient/node';
import * as fs from 'fs';
import { describeFailure, findServer } from './discovery';
import { bundledDocsFile, bundledDocsUrl, docsLine, headingLines, initializationOptions } from './options';

/**
 * The client id. vscode-languageclient reads the trace level from `<id>.trace.server`, so
 * this must stay `pfman` to match the `pfman.trace.server` setting in package.json.
 */
const CLIENT_ID = 'pfman';
const CLIENT_NAME = 'pfman Language Server';

let client: LanguageClient | undefined;
let output: vscode.OutputChannel | undefined;
let traceOutput: vscode.OutputChannel | undefined;
/** One watcher for the extension's lifetime, shared by every client a restart creates. */
let pfWatcher: vscode.FileSystemWatcher | undefined;
/** Serializes start/stop/restart so that overlapping restarts never run two servers. */
let pending: Promise<void> = Promise.resolve();

export function activate(context: vscode.ExtensionContext): void {
  output = vscode.window.createOutputChannel(CLIENT_NAME);
  traceOutput = vscode.window.createOutputChannel(`${CLIENT_NAME} Trace`);
  pfWatcher = vscode.workspace.createFileSystemWatcher('**/*.{pf,rib}');
  context.subscriptions.push(output, traceOutput, pfWatcher);

  context.subscriptions.push(
    vscode.commands.registerCommand('pfman.restartServer', () => enqueue(() => restart(context))),
    vscode.workspace.onDidChangeConfiguration((e) => {
      if (
        e.affectsConfiguration('pfman.server') ||
        e.affectsConfiguration('pfman.preset') ||
        e.affectsConfiguration('pfman.docsUrl') ||
        e.affectsConfiguration('pfman.maxError')
      ) {
        log('pfman settings changed: restarting the server');
        void enqueue(() => restart(context));
      }
    }),
  );

  void enqueue(() => start(context));
}

export function deactivate(): Thenable<void> | undefined {
  return enqueue(stop);
}

function enqueue(step: () => Promise<void>): Promise<void> {
  pending = pending.then(step, step).catch((err: unknown) => {
    log(`unexpected error: ${errorText(err)}`);
  });
  return pending;
}

function log(line: string): void {
  output?.appendLine(`[${new Date().toISOString()}] ${line}`);
}

function errorText(err: unknown): string {
  return err instanceof Error ? err.message : String(err);
}

async function restart(context: vscode.ExtensionContext): Promise<void> {
  await stop();
  await start(context);
}

async function stop(): Promise<void> {
  const running = client;
  client = undefined;
  if (running === undefined) {
    return;
  }
  try {
    if (running.state !== State.Stopped) {
      await running.stop(5000);
    }
  } catch (err) {
    log(`stopping the server failed: ${errorText(err)}`);
  }
  try {
    await running.dispose();
  } catch {
    // Already disposed by a failed start.
  }
}

async function start(context: vscode.ExtensionContext): Promise<void> {
  const config = vscode.workspace.getConfiguration('pfman');
  const settingPath = config.get<string>('server.path');
  const extraArgs = (config.get<unknown[]>('server.extraArgs') ?? []).filter(
    (a): a is string => typeof a === 'string',
  );

  const found = findServer({
    settingPath,
    workspaceFolder: vscode.workspace.workspaceFolders?.[0]?.uri.fsPath,
    extensionPath: context.extensionPath,
    envPath: process.env.PATH,
    platform: process.platform,
  });

  if (found.kind !== 'found') {
    const message = describeFailure(found);
    log(message);
    void showStartError(message);
    return;
  }

  log(`starting ${found.path} (found via ${found.source}) with args ${JSON.stringify(extraArgs)} + --stdio`);

  // TransportKind.stdio makes vscode-languageclient append `--stdio` to the arguments.
  const executable = { command: found.path, args: extraArgs, transport: TransportKind.stdio };
  const serverOptions: ServerOptions = { run: executable, debug: executable };

  // the machine the server checks pixel memory for (pfman.preset), where diagnostic codes
  // link to (pfman.docsUrl or the bundled docs) and the error bound of automatic formats
  // (pfman.maxError)
  const bundledDocs = bundledDocsUrl(context.extensionPath);
  const { options, problems } = initializationOptions(
    { preset: config.get('preset'), docsUrl: config.get('docsUrl'), maxError: config.get('maxError') },
    bundledDocs,
  );
  for (const problem of problems) {
    log(`pfman: ${problem}`);
    void vscode.window.showWarningMessage(`pfman: ${problem}`);
  }
  log(`initializationOptions ${JSON.stringify(options)}`);
  const docsFile = bundledDocsFile(context.extensionPath);
  const headings = bundledDocs === undefined ? new Map<string, number>() : readHeadings(docsFile);

  const clientOptions: LanguageClientOptions = {
    initializationOptions: options,
    documentSelector: [
      { scheme: 'file', language: 'pfman' },
      { scheme: 'untitled', language: 'pfman' },
      // scenes: the diagnostics `pfman check scene.rib` prints
      { scheme: 'file', language: 'pfman-rib' },
    ],
    synchronize: {
      // Sent as workspace/didChangeWatchedFiles so cross-file prototypes and scenes stay current.
      fileEvents: pfWatcher,
    },
    outputChannel: output,
    traceOutputChannel: traceOutput,
    revealOutputChannelOn: RevealOutputChannelOn.Never,
    middleware: {
      // A code's link into the bundled docs opens at the code's heading (VS Code opens a
      // `file:` link at `#L<line>` but not at a Markdown heading's anchor): for pushed,
      // pulled and workspace diagnostics alike.
      handleDiagnostics: (uri, diagnostics, next) => next(uri, linkLines(diagnostics)),
      provideDiagnostics: async (document, previousResultId, token, next) => {
        const report = await next(document, previousResultId, token);
        if (report && report.kind === vsdiag.DocumentDiagnosticReportKind.full) linkLines(report.items);
        return report;
      },
      provideWorkspaceDiagnostics: async (resultIds, token, resultReporter, next) => {
        const fix = <R extends vsdiag.WorkspaceDiagnosticReport | vsdiag.WorkspaceDiagnosticReportPartialResult | null | undefined>(
          report: R,
        ): R => {
          for (const item of report?.items ?? []) if (item.kind === vsdiag.DocumentDiagnosticReportKind.full) linkLines(item.items);
          return report;
        };
        return fix(await next(resultIds, token, (partial) => resultReporter(fix(partial))));
      },
    },
  };

  function linkLines(diagnostics: vscode.Diagnostic[]): vscode.Diagnostic[] {
    for (const d of diagnostics) {
      if (typeof d.code !== 'object' || d.code === null) continue;
      const line = docsLine(d.code.target, String(d.code.value), docsFile, headings);
      if (line !== undefined) d.code = { value: d.code.value, target: d.code.target.with({ fragment: `L${line}` }) };
    }
    return diagnostics;
  }

  const next = new LanguageClient(CLIENT_ID, CLIENT_NAME, serverOptions, clientOptions);
  client = next;
  try {
    await next.start();
    log('server started');
  } catch (err) {
    // vscode-languageclient has already shown its own notification for this failure.
    log(`${found.path} did not start: ${errorText(err)} (its stderr, if any, is above)`);
    if (client === next) {
      client = undefined;
    }
    try {
      await next.dispose();
    } catch {
      // A client whose start failed may refuse to stop; nothing is left running.
    }
  }
}

/** The heading lines of the bundled docs/diagnostics.md (none when it cannot be read). */
function readHeadings(file: string): Map<string, number> {
  try {
    return headingLines(fs.readFileSync(file, 'utf8'));
  } catch (err) {
    log(`cannot read the bundled ${file}: ${errorText(err)}; code links open at the top`);
    return new Map();
  }
}

async function showStartError(message: string): Promise<void> {
  const openSettings = 'Open Settings';
  const showOutput = 'Show Output';
  const choice = await vscode.window.showErrorMessage(message, openSettings, showOutput);
  if (choice === openSettings) {
    await vscode.commands.executeCommand('workbench.action.openSettings', 'pfman.server');
  } else if (choice === showOutput) {
    output?.show(true);
  }
}
