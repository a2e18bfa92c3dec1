// The README's images: screenshots of a report's figures in headless Chromium.
// Usage: node tools/figures.mjs REPORT.html OUTDIR
import { mkdirSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { launch, openReport } from '../test/browser.mjs';

const [report, outDir] = process.argv.slice(2);
if (!report || !outDir) {
  console.error('usage: node tools/figures.mjs REPORT.html OUTDIR');
  process.exit(2);
}
mkdirSync(outDir, { recursive: true });
const browser = await launch();
try {
  const { page, log } = await openReport(browser, resolve(report));
  const errs = [...log.pageErrors, ...log.consoleErrors, ...(await page.evaluate(() => window.tripodReport.errors))];
  if (errs.length) throw new Error(`the report has errors: ${errs[0]}`);
  // the tripod part-way through the first move
  await page.evaluate(() => window.tripodReport.view.setTime(0.45 * window.tripodReport.view.state().T));
  await page.waitForTimeout(300);
  const shots = [['view3d', 'view3d.png'], ['summary', 'summary.png'], ['fig3-box', 'fig3_service_area.png'], ['fig6-box', 'fig6_forces.png'],
    ['fig8-box', 'fig8_paths.png'], ['fig9-box', 'fig9_closed_loop.png'], ['fig-rates-box', 'rod_rates.png']];
  for (const [id, file] of shots) {
    const e = await page.$(`#${id}`);
    if (!e) continue;
    await e.screenshot({ path: join(outDir, file) });
    console.log(`${id} -> ${join(outDir, file)}`);
  }
} finally {
  await browser.close();
}
