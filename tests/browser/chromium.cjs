// Debian's Chromium, headless, through playwright-core: a fresh profile and the flags this
// machine needs (no sandbox as root, no GPU, no QUIC, no background networking: the network is
// closed and Chromium's own connections would be refused). Shared by the browser test and
// attach_page.cjs.
'use strict';
const fs = require('fs');
const os = require('os');
const path = require('path');

async function launch(modules, bin, viewport) {
  const { chromium } = require(path.join(modules, 'playwright-core'));
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'svnav-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: bin || '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: viewport || { width: 1240, height: 1000 },
  });
  const close = async () => {
    await context.close();
    fs.rmSync(profile, { recursive: true, force: true });
  };
  return { context, close };
}

module.exports = { launch };
