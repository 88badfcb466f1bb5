// Drives vsi serve's page in headless Chromium as a clinician would: pick a preset, drag the
// pupil slider, see the picture change, download it and its animation. Run by
// tests/cli/cli_serve.rs as
//   node tests/e2e/serve.mjs URL OUT_DIR
// with vsi serve listening at URL; writes OUT_DIR/page.png (a screenshot),
// OUT_DIR/downloaded.png and OUT_DIR/animation.mp4, prints one JSON line of what it saw,
// and exits 1 on any failure.
import { chromium } from "playwright-core";
import { writeFileSync } from "node:fs";
import { join } from "node:path";

const [url, out] = process.argv.slice(2);
const executablePath = process.env.CHROMIUM || "/usr/bin/chromium";
// Without the background-networking flags Chromium keeps trying hosts a closed network refuses.
const browser = await chromium.launch({
  executablePath,
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const problems = [];
try {
  const context = await browser.newContext({ acceptDownloads: true, viewport: { width: 1400, height: 1000 } });
  const page = await context.newPage();
  page.on("console", (m) => { if (m.type() === "error") problems.push(`console: ${m.text()}`); });
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
  await page.goto(url);
  const picture = page.locator("#picture");
  const renders = async () => Number((await picture.getAttribute("data-renders")) || 0);
  const waitFull = async (after, what) => {
    await page.waitForFunction(
      (n) => { const i = document.querySelector("#picture"); return Number(i.dataset.renders || 0) > n && !i.classList.contains("preview"); },
      after, { timeout: 120000 }).catch(() => { throw new Error(`no full-size picture after ${what}`); });
  };
  await waitFull(0, "loading the page");

  // Pick a preset: the normal eye, then keratoconus again.
  let n = await renders();
  await page.selectOption("#side-a .eye", "normal");
  await waitFull(n, "choosing the normal eye");
  n = await renders();
  await page.selectOption("#side-a .eye", "keratoconus");
  await waitFull(n, "choosing keratoconus");
  const before = await picture.screenshot();
  const idBefore = await picture.getAttribute("data-result");

  // Drag the pupil slider from its right end (the measured pupil) most of the way left,
  // slowly enough that previews come back while it moves.
  await page.evaluate(() => {
    window.sawPreview = false;
    const img = document.querySelector("#picture");
    new MutationObserver(() => { if (img.classList.contains("preview")) window.sawPreview = true; })
      .observe(img, { attributes: true });
  });
  n = await renders();
  const slider = page.locator("#side-a .pupil");
  const box = await slider.boundingBox();
  const y = box.y + box.height / 2;
  await page.mouse.move(box.x + box.width - 4, y);
  await page.mouse.down();
  for (let i = 1; i <= 8; i++) {
    await page.mouse.move(box.x + box.width * (1 - 0.1 * i), y, { steps: 2 });
    await page.waitForTimeout(250);
  }
  await page.mouse.up();
  await waitFull(n, "dragging the pupil slider");
  const pupil = await page.locator("#side-a .pupil-out").textContent();
  const after = await picture.screenshot();
  const idAfter = await picture.getAttribute("data-result");
  const sawPreview = await page.evaluate(() => window.sawPreview);
  if (idAfter === idBefore) problems.push("the picture's result did not change with the pupil");
  if (Buffer.compare(before, after) === 0) problems.push("the picture looks the same after the pupil moved");

  // Download the picture.
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("#download-png")]);
  const saved = join(out, "downloaded.png");
  await download.saveAs(saved);
  // Make the pupil animation and download it.
  const [clip] = await Promise.all([
    page.waitForEvent("download", { timeout: 120000 }),
    page.click("#make-animation"),
  ]);
  const animation = join(out, "animation.mp4");
  await clip.saveAs(animation);
  await page.screenshot({ path: join(out, "page.png"), fullPage: true });
  const status = await page.locator("#status").textContent();
  console.log(JSON.stringify({ pupil, status, idBefore, idAfter, sawPreview, downloaded: saved, animation, problems }));
} catch (e) {
  problems.push(String(e && e.message ? e.message : e));
  console.log(JSON.stringify({ problems }));
} finally {
  await browser.close();
}
process.exit(problems.length ? 1 : 0);
