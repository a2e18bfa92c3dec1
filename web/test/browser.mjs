// Opening a report in Debian's headless Chromium (driven by playwright-core), and reading the PNG
// screenshots it takes: shared by the browser test and the README's figures.
import { chromium } from 'playwright-core';
import { inflateSync } from 'node:zlib';
import { pathToFileURL } from 'node:url';

export const CHROMIUM = process.env.TRIPOD_CHROMIUM || '/usr/bin/chromium';

// as root, with no network: no sandbox, no GPU, no background connections (a fresh profile is
// playwright's default for launch())
export async function launch() {
  return chromium.launch({
    executablePath: CHROMIUM,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
  });
}

// opens the page with every request but file: and data: refused and recorded, and the console's
// errors and the page's exceptions recorded; waits until the report says it is drawn
export async function openReport(browser, file, viewport = { width: 1300, height: 900 }) {
  const page = await browser.newPage({ viewport });
  const log = { consoleErrors: [], pageErrors: [], external: [] };
  page.on('console', (m) => { if (m.type() === 'error') log.consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => log.pageErrors.push(String(e)));
  await page.route('**/*', (route) => {
    const u = route.request().url();
    if (u.startsWith('file:') || u.startsWith('data:') || u.startsWith('blob:')) return route.continue();
    log.external.push(u);
    return route.abort();
  });
  await page.goto(pathToFileURL(file).href);
  await page.waitForFunction(() => window.tripodReport && (window.tripodReport.ready || window.tripodReport.errors.length > 0),
    null, { timeout: 120000 });
  return { page, log };
}

// a minimal PNG decoder for Chromium's screenshots: 8-bit RGB or RGBA, not interlaced
export function decodePng(buf) {
  if (buf.readUInt32BE(0) !== 0x89504e47) throw new Error('not a PNG');
  let off = 8, width = 0, height = 0, type = 0;
  const idat = [];
  while (off < buf.length) {
    const len = buf.readUInt32BE(off), kind = buf.toString('latin1', off + 4, off + 8);
    const body = buf.subarray(off + 8, off + 8 + len);
    if (kind === 'IHDR') {
      width = body.readUInt32BE(0), height = body.readUInt32BE(4);
      if (body[8] !== 8 || body[12] !== 0) throw new Error('only 8-bit, non-interlaced PNG');
      type = body[9];
    } else if (kind === 'IDAT') idat.push(body);
    else if (kind === 'IEND') break;
    off += 12 + len;
  }
  const bpp = type === 6 ? 4 : type === 2 ? 3 : 0;
  if (!bpp) throw new Error(`PNG colour type ${type} not read`);
  const raw = inflateSync(Buffer.concat(idat)), stride = width * bpp;
  const out = Buffer.alloc(width * height * 4), prev = Buffer.alloc(stride), cur = Buffer.alloc(stride);
  for (let y = 0; y < height; ++y) {
    const f = raw[y * (stride + 1)], line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let i = 0; i < stride; ++i) {
      const a = i >= bpp ? cur[i - bpp] : 0, b = prev[i], c = i >= bpp ? prev[i - bpp] : 0;
      let v = line[i];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) {
        const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      cur[i] = v & 255;
    }
    for (let x = 0; x < width; ++x) {
      out[(y * width + x) * 4] = cur[x * bpp], out[(y * width + x) * 4 + 1] = cur[x * bpp + 1], out[(y * width + x) * 4 + 2] = cur[x * bpp + 2];
      out[(y * width + x) * 4 + 3] = bpp === 4 ? cur[x * bpp + 3] : 255;
    }
    cur.copy(prev);
  }
  return { width, height, data: out };
}

// how much of an image is not its most common colour, and how many colours it has
export function pixelStats(png) {
  const counts = new Map();
  const n = png.width * png.height;
  for (let i = 0; i < n; ++i) {
    const k = png.data.readUInt32BE(i * 4);
    counts.set(k, (counts.get(k) || 0) + 1);
  }
  const top = Math.max(...counts.values());
  return { distinct: counts.size, drawn: 1 - top / n, pixels: n };
}

// the fraction of pixels that differ between two images of the same size
export function difference(a, b) {
  if (a.width !== b.width || a.height !== b.height) return 1;
  let d = 0;
  for (let i = 0; i < a.width * a.height; ++i) if (a.data.readUInt32BE(i * 4) !== b.data.readUInt32BE(i * 4)) ++d;
  return d / (a.width * a.height);
}
