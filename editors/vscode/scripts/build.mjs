// Bundles src/extension.ts and its dependencies into dist/extension.js with esbuild.
// Usage: node scripts/build.mjs [--production] [--watch] [--tests]
//   --tests bundles test/unit/*.test.ts into out-test/ for `node --test` instead.
// The extension build also copies the repository's docs/diagnostics.md to docs/, where the
// diagnostic codes' links point when pfman.docsUrl is empty (src/options.ts).
import * as esbuild from 'esbuild';
import * as fs from 'node:fs';

const production = process.argv.includes('--production');
const watch = process.argv.includes('--watch');
const tests = process.argv.includes('--tests');

const common = {
  bundle: true,
  platform: 'node',
  format: 'cjs',
  target: 'node20',
  external: ['vscode'],
  logLevel: 'warning',
};

const options = tests
  ? {
      ...common,
      entryPoints: fs
        .readdirSync('test/unit')
        .filter((f) => f.endsWith('.test.ts'))
        .map((f) => `test/unit/${f}`),
      outdir: 'out-test',
      sourcemap: true,
    }
  : {
      ...common,
      entryPoints: ['src/extension.ts'],
      outfile: 'dist/extension.js',
      sourcemap: !production,
      minify: production,
      logLevel: 'info',
    };

if (!tests) {
  const from = new URL('../../../docs/diagnostics.md', import.meta.url);
  const to = new URL('../docs/', import.meta.url);
  if (!fs.existsSync(from)) {
    console.error(`build.mjs: ${from.pathname} is missing; the extension is built from a pfman checkout`);
    process.exit(1);
  }
  fs.mkdirSync(to, { recursive: true });
  fs.copyFileSync(from, new URL('diagnostics.md', to));
}

if (watch) {
  const ctx = await esbuild.context(options);
  await ctx.watch();
} else {
  await esbuild.build(options);
}
