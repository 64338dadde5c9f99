// Keeps the live view page open in headless Chromium (Debian's, via playwright-core) until the
// server goes away or SECONDS pass: a browser attached for measurements (measure_latency.sh).
// node attach_page.cjs URL SECONDS NODE_MODULES [CHROMIUM]
'use strict';
const [url, seconds, modules, bin] = process.argv.slice(2);
const chromium = require('./chromium.cjs');
(async () => {
  const { context, close } = await chromium.launch(modules, bin);
  const page = context.pages()[0] || await context.newPage();
  await page.goto(url);
  const end = Date.now() + Number(seconds) * 1000;
  let frames = 0;
  let stop = false;
  process.on('SIGINT', () => { stop = true; });  // measure_latency.sh: the run has ended
  while (!stop && Date.now() < end) {
    try {
      await page.waitForTimeout(1000);
      frames = Number(await page.textContent('#frame-updates'));
    } catch (e) { break; }
  }
  console.log('attach_page: ' + frames + ' frame updates shown');
  await close();
})();
