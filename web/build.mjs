// Bundles the report's script (src/report.js with three.js and Plotly.js) into one file that
// `tripod report` inlines into every page, and copies the page's template and style beside it; and
// bundles the console (src/console/main.js with three.js and uPlot, and its style) that `tripod station`
// serves, with its page, into CONSOLEDIR.
// Usage: node build.mjs OUTDIR [CONSOLEDIR]
import { build } from 'esbuild';
import { copyFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error('usage: node build.mjs OUTDIR');
  process.exit(2);
}
mkdirSync(out, { recursive: true });
await build({
  entryPoints: [join(here, 'src/report.js')],
  bundle: true,
  minify: true,
  format: 'iife',
  target: 'es2020',
  legalComments: 'eof',   // the libraries' licence notices travel with them
  logLevel: 'warning',
  outfile: join(out, 'report.js'),
});
for (const f of ['template.html', 'report.css']) copyFileSync(join(here, 'src', f), join(out, f));
const consoleOut = process.argv[3];
if (consoleOut) {
  mkdirSync(consoleOut, { recursive: true });
  await build({
    entryPoints: [join(here, 'src/console/main.js')],
    bundle: true,
    minify: true,
    format: 'iife',
    target: 'es2020',
    legalComments: 'eof',
    logLevel: 'warning',
    outfile: join(consoleOut, 'console.js'),  // (and its style, console.css, beside it)
  });
  await build({
    entryPoints: [join(here, 'src/console/jog_worker.js')],
    bundle: true, minify: true, format: 'iife', target: 'es2020', logLevel: 'warning',
    outfile: join(consoleOut, 'jog-worker.js'),
  });
  copyFileSync(join(here, 'src/console/index.html'), join(consoleOut, 'index.html'));
}
