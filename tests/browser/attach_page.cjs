// Keeps the live view page open in headless Chromium (Debian's, via playwright-core) until the
// server goes away or SECONDS pass: a browser attached for measurements (measure_latency.sh).
// node attach_page.cjs URL SECONDS NODE_MODULES [CHROMIUM]
'use strict';
const fs = require('fs');
const os = require('os');
const path = require('path');
const [url, seconds, modules, bin] = process.argv.slice(2);
const { chromium } = require(path.join(modules, 'playwright-core'));
(async () => {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'svnav-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: bin || '/usr/bin/chromium', headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const page = context.pages()[0] || await context.newPage();
  await page.goto(url);
  const end = Date.now() + Number(seconds) * 1000;
  let frames = 0;
  while (Date.now() < end) {
    await page.waitForTimeout(1000);
    try {
      frames = Number(await page.textContent('#frame-updates'));
    } catch (e) { break; }
  }
  console.log('attach_page: ' + frames + ' frame updates shown');
  await context.close();
  fs.rmSync(profile, { recursive: true, force: true });
})();
