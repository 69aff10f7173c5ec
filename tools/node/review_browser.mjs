// Drive a review page (bumpkit review) in headless Chromium and print what it saw as JSON.
//   node review_browser.mjs CONFIG.json
// CONFIG: {"page": URL, "file": the same page as a file: URL, "big": URL of a large page or null,
//          "screenshot": PNG path of the 3D view}
// The browser is the headless Chromium inside the npm package @sparticuz/chromium, never a
// system one, so what this checks holds on a fresh machine without root. The package unpacks
// into os.tmpdir(): pointed at node_modules/.cache/bumpkit-chromium, the copy is this
// checkout's own (npm ci starts it afresh) and not whatever another /tmp/chromium holds. Its
// Amazon Linux 2023 mode is asked for so that it also unpacks and uses the libraries it ships
// (NSS, NSPR, ...) and its own fonts (FONTCONFIG_PATH): nothing of the system's Chromium
// dependencies or fonts is needed, and text renders the same everywhere.
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
process.env.TMPDIR = path.join(here, 'node_modules', '.cache', 'bumpkit-chromium');
fs.mkdirSync(process.env.TMPDIR, { recursive: true });
process.env.AWS_EXECUTION_ENV = 'AWS_Lambda_nodejs20.x';
delete process.env.FONTCONFIG_PATH;
const { default: chromium } = await import('@sparticuz/chromium');  // after the environment is set
const { default: puppeteer } = await import('puppeteer-core');

const T0 = Date.now(), stages = {};
const mark = (name) => { stages[name] = Date.now() - T0; };
const config = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const VIEW = { width: 1280, height: 900, deviceScaleFactor: 1 };
// its defaults, less the two that would let a page reach what a normal browser refuses
const args = chromium.args.filter((a) => a !== '--disable-web-security' && a !== '--allow-running-insecure-content');
const browser = await puppeteer.launch({ executablePath: await chromium.executablePath(), args,
  headless: 'shell', defaultViewport: VIEW });
const out = { stages };
mark('launched');

async function open(url, { javascript = true } = {}) {
  const page = await browser.newPage();
  await page.setJavaScriptEnabled(javascript);
  const problems = [];
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`pageerror: ${e.message}`));
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  page.on('response', (r) => { if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`); });
  const t0 = Date.now();
  await page.goto(url, { waitUntil: 'load' });
  return { page, problems, loadMs: Date.now() - t0 };
}

// the count after choosing a filter, and how long the page took to apply it (sync work + a frame)
async function choose(page, name, value) {
  return page.evaluate((name, value) => new Promise((resolve) => {
    const el = document.querySelector(`#filters [name="${name}"]`);
    const t0 = performance.now();
    el.value = value;
    el.dispatchEvent(new Event(el.tagName === 'INPUT' ? 'input' : 'change', { bubbles: true }));
    requestAnimationFrame(() => resolve({
      ms: performance.now() - t0,
      visible: [...document.querySelectorAll('article.card')].filter((c) => !c.hidden).map((c) => c.dataset.name),
      count: document.getElementById('count').textContent,
    }));
  }), name, value);
}

// pixels of the 3D view's canvas that are not the background, a hash of them, and with
// png: true the pixels themselves (a PNG data URL of the canvas as drawn, no page compositing)
async function coverage(page, png = false) {
  return page.evaluate((png) => {
    const src = document.querySelector('#viewer-canvas canvas');
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let covered = 0, sum = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - 0x33) + Math.abs(d[i + 1] - 0x33) + Math.abs(d[i + 2] - 0x33) > 6) covered++;
      sum = (sum * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) % 1000000007;
    }
    return { covered: covered / (c.width * c.height), hash: sum, width: c.width, height: c.height,
      png: png ? c.toDataURL('image/png') : undefined };
  }, png);
}

async function toggle(page, name) {
  await page.click(`#viewer input[name="${name}"]`);
  return coverage(page);
}

try {
  const { page, problems, loadMs } = await open(config.page);
  out.loadMs = loadMs;
  out.title = await page.title();
  out.xss = await page.evaluate(() => [window.__xss, document.querySelectorAll('main script').length]);
  out.cards = await page.evaluate(() => [...document.querySelectorAll('article.card')].map((c) => c.dataset.name));
  // keyboard: Tab from the top of the page reaches the filter controls, in order
  out.tabOrder = [];
  for (let i = 0; i < 6; i++) {
    await page.keyboard.press('Tab');
    out.tabOrder.push(await page.evaluate(() => document.activeElement.name || document.activeElement.tagName));
  }
  // every image: made eager, then loaded and decoded
  await page.evaluate(() => [...document.images].forEach((i) => { i.loading = 'eager'; }));
  await page.waitForFunction(() => [...document.images].every((i) => i.complete), { timeout: 15000 });
  out.images = await page.evaluate(() => [...document.images].map((i) => [i.getAttribute('src'), i.naturalWidth]));
  mark('images');
  out.filterFailed = await choose(page, 'show', 'failed');
  out.filterWarnings = await choose(page, 'show', 'warnings');
  await choose(page, 'show', 'all');
  out.filterStep = await choose(page, 'step', 'tangents');
  await choose(page, 'step', '');
  out.search = await choose(page, 'q', 'spot');
  await choose(page, 'q', '');
  mark('filters');
  // the 3D view of the first card with a GLB
  await page.click('button.view3d');
  await page.waitForFunction(() => ['ready', 'error'].includes(document.getElementById('viewer').dataset.state),
    { timeout: 30000 });
  out.viewer = {
    state: await page.$eval('#viewer', (d) => d.dataset.state),
    status: await page.$eval('#viewer-status', (p) => p.textContent),
    name: await page.$eval('#viewer-name', (p) => p.textContent),
  };
  if (out.viewer.state === 'ready') {
    out.viewer.base = await coverage(page, true);
    fs.writeFileSync(config.screenshot, Buffer.from(out.viewer.base.png.split(',')[1], 'base64'));
    delete out.viewer.base.png;
    out.viewer.normalOff = await toggle(page, 'normalmap');
    await toggle(page, 'normalmap');
    out.viewer.checker = await toggle(page, 'checker');
    await toggle(page, 'checker');
    out.viewer.wireframe = await toggle(page, 'wireframe');
    await toggle(page, 'wireframe');
    out.viewer.frames = await toggle(page, 'frames');
    await toggle(page, 'frames');
    out.viewer.again = await coverage(page);
  }
  out.problems = problems;
  await page.close();
  mark('viewer');
  // without JavaScript: every card and its images (browsers load lazy images eagerly then)
  const plain = await open(config.page, { javascript: false });
  await plain.page.waitForFunction(() => [...document.images].every((i) => i.complete), { timeout: 15000 });
  out.plain = await plain.page.evaluate(() => ({
    cards: [...document.querySelectorAll('article.card')].filter((c) => c.offsetHeight > 0).length,
    images: [...document.images].map((i) => i.naturalWidth),
    tables: document.querySelectorAll('table.tasks').length,
    toolbarShown: !document.getElementById('filters').hidden,
  }));
  out.plain.problems = plain.problems;
  await plain.page.close();
  mark('plain');
  // from file: the page and its filters work; the 3D view says it needs HTTP
  if (config.file) {
    const local = await open(config.file);
    out.file = { count: (await choose(local.page, 'show', 'failed')).count };
    await choose(local.page, 'show', 'all');
    await local.page.click('button.view3d');
    await local.page.waitForFunction(() => document.getElementById('viewer').dataset.state === 'error',
      { timeout: 15000 });
    out.file.status = await local.page.$eval('#viewer-status', (p) => p.textContent);
    await local.page.close();
    mark('file');
  }
  if (config.big) {
    const big = await open(config.big);
    // (page.evaluate, not $$eval: that makes a handle per card, seconds for 2,000)
    out.big = { loadMs: big.loadMs, cards: await big.page.evaluate(() => document.querySelectorAll('article.card').length) };
    const failed = await choose(big.page, 'show', 'failed');
    await choose(big.page, 'show', 'all');
    const search = await choose(big.page, 'q', 'asset_0199');
    const sorted = await choose(big.page, 'sort', 'wall');
    out.big.failed = { ms: failed.ms, count: failed.count };
    out.big.search = { ms: search.ms, count: search.count };
    out.big.sort = { ms: sorted.ms, count: sorted.count };
    out.big.problems = big.problems;
    mark('big');
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
