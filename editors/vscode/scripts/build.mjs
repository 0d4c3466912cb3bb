// Bundles src/extension.ts and its dependencies into dist/extension.js with esbuild.
// Usage: node scripts/build.mjs [--production] [--watch] [--tests]
//   --tests bundles test/unit/*.test.ts into out-test/ for `node --test` instead.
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

if (watch) {
  const ctx = await esbuild.context(options);
  await ctx.watch();
} else {
  await esbuild.build(options);
}
