// Keeps the live view page open in headless Chromium (Debian's, via playwright-core) until the
// server goes away, SIGINT comes or SECONDS pass: a browser attached for measurements
// (measure_latency.sh). TARGET is the page's URL, or a file to watch for it (svnav-drive's
// stderr): then Chromium is started first, "attach_page: ready" printed, and the page opened as
// soon as the URL appears, so that starting the browser is not part of the measured run.
// node attach_page.cjs TARGET SECONDS NODE_MODULES [CHROMIUM]
'use strict';
const fs = require('fs');
const [target, seconds, modules, bin] = process.argv.slice(2);
const chromium = require('./chromium.cjs');

function sleep(ms) { return new Promise((resolve) => setTimeout(resolve, ms)); }

async function urlOf(t) {
  if (/^https?:\/\//.test(t)) return t;
  for (;;) {
    const text = fs.existsSync(t) ? fs.readFileSync(t, 'utf8') : '';
    const m = text.match(/http:\/\/127\.0\.0\.1:[0-9]+\//);
    if (m) return m[0];
    await sleep(20);
  }
}

(async () => {
  let stop = false;
  process.on('SIGINT', () => { stop = true; });  // measure_latency.sh: the run has ended
  const { context, close } = await chromium.launch(modules, bin);
  const page = context.pages()[0] || await context.newPage();
  console.log('attach_page: ready');
  const url = await urlOf(target);
  const t0 = Date.now();
  await page.goto(url);
  const end = Date.now() + Number(seconds) * 1000;
  let frames = 0;
  while (!stop && Date.now() < end) {
    try {
      await page.waitForTimeout(500);
      frames = Number(await page.textContent('#frame-updates'));
    } catch (e) { break; }
  }
  const s = (Date.now() - t0) / 1000;
  console.log('attach_page: ' + frames + ' frame updates shown in ' + s.toFixed(1) + ' s (' +
              (frames / s).toFixed(1) + ' per s)');
  await close();
})();
