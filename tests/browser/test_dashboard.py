"""The dashboard in a real headless Chromium (Debian's chromium, chromium-driver and
python3-selenium) against a real pbgid on 127.0.0.1: upload examples/cornell.gltf through the drop
zone's file input, submit preset=draft, watch the job finish, check that the shown image is the
job's PNG pixel for pixel, switch to the indirect AOV, cancel a running job from the list, load
every page at 1280x800 and 390x844 with no console error and no sideways scrolling, and the token
login. A missing browser fails the test: it is no skip."""
import argparse
import json
import os
import shutil
import sys
import tempfile
import time
import urllib.error
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "server"))
from harness import Daemon, TestFailure, check, log  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
SIZES = {"desktop": (1280, 800), "phone": (390, 844)}


def require_browser():
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not os.path.exists(p)]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("python3-selenium (for %s)" % sys.executable)
    if missing:
        raise TestFailure("the browser test needs %s: run deploy/install-deps.sh" %
                          ", ".join(missing))


def browser(width, height):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
              "--disable-extensions", "--no-first-run", "--force-device-scale-factor=1",
              "--window-size=%d,%d" % (width, height)):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    driver.set_window_size(width, height)
    driver.set_script_timeout(30)
    return driver


class Page:
    """One browser on one daemon; every step checks the console."""

    def __init__(self, driver, daemon, shots):
        self.d = driver
        self.daemon = daemon
        self.shots = shots

    def url(self, frag=""):
        return self.daemon.url("/") + frag

    def open(self, frag):
        self.d.get(self.url(frag))

    def wait(self, what, cond, timeout=60):
        deadline = time.time() + timeout
        last = None
        while time.time() < deadline:
            try:
                last = cond()
                if last:
                    return last
            except Exception as e:  # noqa: BLE001 - element not there yet
                last = e
            time.sleep(0.05)
        self.shot("timeout")
        raise TestFailure("timed out waiting for %s (last: %r)" % (what, last))

    def css(self, selector):
        from selenium.webdriver.common.by import By
        return self.d.find_element(By.CSS_SELECTOR, selector)

    def all(self, selector):
        from selenium.webdriver.common.by import By
        return self.d.find_elements(By.CSS_SELECTOR, selector)

    def js(self, script, *args):
        return self.d.execute_script(script, *args)

    def shot(self, name):
        if self.shots:
            w = self.d.get_window_size()["width"]
            self.d.save_screenshot(os.path.join(self.shots, "%s_%d.png" % (name, w)))

    def console_errors(self):
        """Fails on any console error or warning logged since the last call."""
        bad = [e for e in self.d.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
        check(not bad, "browser console: %s" % json.dumps(bad, indent=1))

    def no_sideways_scroll(self, what):
        w = self.js("return [document.documentElement.scrollWidth, window.innerWidth]")
        check(w[0] <= w[1] + 1, "%s scrolls sideways at %d px: content %d px wide" %
              (what, w[1], w[0]))


# Draws both images to canvases and counts differing bytes (the <img> shows a blob: URL).
PIXELS_JS = """
const done = arguments[arguments.length - 1];
(async () => {
  const img = document.querySelector(arguments[0]);
  const res = await fetch(arguments[1], {headers: arguments[2] ? {Authorization: 'Bearer ' + arguments[2]} : {}});
  const api = await createImageBitmap(await res.blob());
  const read = (src) => {
    const c = document.createElement('canvas');
    c.width = src.naturalWidth || src.width; c.height = src.naturalHeight || src.height;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0);
    return g.getImageData(0, 0, c.width, c.height);
  };
  const a = read(img), b = read(api);
  let diff = 0, lit = 0, sum = 0;
  for (let i = 0; i < a.data.length; i++) { if (a.data[i] !== b.data[i]) diff++; if (a.data[i] > 8) lit++; if (i % 4 !== 3) sum += a.data[i]; }
  done({w: a.width, h: a.height, bw: b.width, bh: b.height, diff, lit, sum});
})().catch((e) => done({error: String(e)}));
"""


# The +1 EV beauty preview against the job's PNG: each channel linearised, doubled and encoded
# again; 8-bit input leaves up to 2 codes of rounding. Returns the worst difference, compared
# pixels and the mean code of the preview over the mean of the PNG.
EXPOSURE_JS = """
const done = arguments[arguments.length - 1];
(async () => {
  const read = async (url) => {
    const bmp = await createImageBitmap(await (await fetch(url)).blob());
    const c = document.createElement('canvas');
    c.width = bmp.width; c.height = bmp.height;
    const g = c.getContext('2d');
    g.drawImage(bmp, 0, 0);
    return g.getImageData(0, 0, c.width, c.height).data;
  };
  const a = await read(arguments[0]), b = await read(arguments[1]);
  const lin = (c) => { c /= 255; return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4); };
  const srgb = (v) => 255 * (v <= 0.0031308 ? v * 12.92 : 1.055 * Math.pow(v, 1 / 2.4) - 0.055);
  let worst = 0, n = 0, sa = 0, sb = 0;
  for (let i = 0; i < a.length; i++) {
    if (i % 4 === 3) continue;
    sa += a[i]; sb += b[i];
    const want = srgb(Math.min(1, 2 * lin(a[i])));
    if (want > 250) continue;
    worst = Math.max(worst, Math.abs(want - b[i]));
    n++;
  }
  done({worst, n, ratio: sb / sa});
})().catch((e) => done({error: String(e)}));
"""


def job_flow(args, workdir, shots):
    daemon = Daemon(args.pbgid, workdir, ["--threads", "2"], name="open").start()
    driver = browser(*SIZES["desktop"])
    p = Page(driver, daemon, shots)
    try:
        # Submit: the drop zone's file input, preset draft, a small size.
        p.open("#/submit")
        p.wait("the submit form", lambda: p.css("#scene-file"))
        p.console_errors()
        p.css("#scene-file").send_keys(os.path.join(args.source, "examples", "cornell.gltf"))
        p.wait("the upload", lambda: "triangles" in p.css("#scene-info").text)
        for sel, value in (("#width", "64"), ("#height", "64")):
            p.css(sel).clear()
            p.css(sel).send_keys(value)
        from selenium.webdriver.support.ui import Select
        Select(p.css("#set-preset")).select_by_value("draft")
        check(len(p.all("#more-settings [data-setting]")) >= 10,
              "the form lists the settings the server reports")
        p.shot("submit")
        p.css("#submit").click()
        p.wait("the job page", lambda: "#/job/" in driver.current_url)
        job_id = driver.current_url.split("#/job/")[1]
        log("submitted", job_id)

        # The job page follows the job to completion and shows its image.
        p.wait("the job to complete", lambda: p.css("#job-image").get_attribute("data-aov") == "beauty")
        check(daemon.job(job_id)["state"] == "completed", "the job completed")
        check(daemon.job(job_id)["settings"]["preset"] == "draft", "preset=draft was sent")
        px = driver.execute_async_script(PIXELS_JS, "#job-image",
                                         "/v1/jobs/%s/output.png" % job_id, "")
        log("beauty pixels", px)
        check(px.get("error") is None and (px["w"], px["h"]) == (64, 64) == (px["bw"], px["bh"]),
              "the shown image is 64x64: %r" % px)
        check(px["diff"] == 0 and px["lit"] > 1000,
              "the shown image equals the job's PNG: %r" % px)
        p.shot("job")

        # The indirect AOV: another image, the daemon's indirect preview.
        p.css("label[for=aov-indirect]").click()
        p.wait("the indirect AOV", lambda: p.css("#job-image").get_attribute("data-aov") == "indirect")
        ind = driver.execute_async_script(PIXELS_JS, "#job-image",
                                          "/v1/jobs/%s/output.png" % job_id, "")
        check(ind["diff"] > 1000, "the indirect AOV differs from beauty: %r" % ind)
        same = driver.execute_async_script(PIXELS_JS, "#job-image",
                                           "/v1/jobs/%s/output.png?aov=indirect&exposure=0" % job_id, "")
        check(same["diff"] == 0, "the shown image is the indirect preview: %r" % same)
        p.shot("job_indirect")

        # Exposure from the keyboard: two steps of 0.5 EV, the daemon's preview at +1 EV.
        from selenium.webdriver.common.keys import Keys
        p.css("#exposure").send_keys(Keys.ARROW_RIGHT, Keys.ARROW_RIGHT)
        p.wait("the +1 EV preview",
               lambda: p.css("#job-image").get_attribute("data-src").endswith("aov=indirect&exposure=1"))
        up = driver.execute_async_script(PIXELS_JS, "#job-image",
                                         "/v1/jobs/%s/output.png?aov=indirect&exposure=1" % job_id, "")
        check(up["diff"] == 0 and up["sum"] > 1.3 * same["sum"],
              "+1 EV is the daemon's preview and brighter: %r vs %r" % (up, same))
        ev = driver.execute_async_script(EXPOSURE_JS, "/v1/jobs/%s/output.png" % job_id,
                                         "/v1/jobs/%s/output.png?aov=beauty&exposure=1" % job_id)
        log("exposure +1 against the PNG", ev)
        check(ev.get("error") is None and ev["n"] > 10000 and ev["worst"] <= 2.5 and ev["ratio"] > 1.2,
              "beauty at +1 EV is the PNG's linear values doubled: %r" % ev)
        for query, status in (("aov=bogus", 400), ("exposure=abc", 400), ("exposure=99", 400)):
            r = daemon.get("/v1/jobs/%s/output.png?%s" % (job_id, query))
            check(r.status == status, "output.png?%s: %r" % (query, r))

        # Keyboard: Tab reaches the nav, the layer choice and the downloads.
        reached = set()
        body = p.css("body")
        p.js("document.activeElement.blur(); window.scrollTo(0, 0)")
        for _ in range(40):
            driver.switch_to.active_element.send_keys(Keys.TAB) if reached else body.send_keys(Keys.TAB)
            reached.add(p.js("const a = document.activeElement; return a.id || a.getAttribute('href') || a.tagName"))
        for want in ("#/jobs", "aov-indirect", "download-png", "download-exr", "exposure"):
            check(want in reached, "Tab reaches %s (reached %s)" % (want, sorted(reached)))
        p.console_errors()

        # The list: the job done at 100%; a slow job appears live, runs, and is canceled.
        p.open("#/jobs")
        row = "#jobs-body tr[data-id='%s']" % job_id
        p.wait("the completed row", lambda: p.css(row).get_attribute("data-state") == "completed")
        check(p.css(row + " [role=progressbar]").get_attribute("aria-valuenow") == "100",
              "the progress bar reached done")
        scene = daemon.job(job_id)["scene"]
        # Slow enough to be canceled running on a fast machine too (bounces 6 bake ~10 s here).
        slow = daemon.submit(scene, width=256, height=256,
                             settings={"preset": "preview", "bounces": 6})["id"]
        srow = "#jobs-body tr[data-id='%s']" % slow
        p.wait("the new job, live", lambda: p.css(srow).get_attribute("data-state") == "running", 90)
        p.wait("its progress", lambda: float(p.css(srow + " [role=progressbar]").get_attribute("aria-valuenow")) > 0)
        # A job queued behind it: raise its priority with the list's button.
        waiting = daemon.submit(scene, width=48, height=48, settings={"preset": "draft"})["id"]
        wrow = "#jobs-body tr[data-id='%s']" % waiting
        p.wait("the queued job", lambda: p.css(wrow).get_attribute("data-state") == "queued")
        p.css(wrow + " button[aria-label^='Raise priority']").click()
        p.wait("priority 60", lambda: p.css(wrow).get_attribute("data-priority") == "60")
        check(daemon.job(waiting)["priority"] == 60, "the priority was changed")
        p.shot("jobs_running")
        p.css(srow + " button.cancel").click()
        p.wait("the canceled state", lambda: p.css(srow).get_attribute("data-state") == "canceled")
        check(daemon.job(slow)["state"] == "canceled", "the job was canceled")
        # The queued job runs next; its bar reaches done in the list, live.
        p.wait("the queued job done", lambda: p.css(wrow).get_attribute("data-state") == "completed")
        check(p.css(wrow + " [role=progressbar]").get_attribute("aria-valuenow") == "100",
              "the progress bar reached done")
        p.shot("jobs")
        p.console_errors()

        # A second completed job, to compare against.
        other = daemon.submit(scene, width=64, height=64, settings={"preset": "preview"})["id"]
        daemon.wait_job(other)

        # Every page at both sizes.
        for size, (w, h) in SIZES.items():
            driver.set_window_size(w, h)
            pages = (("#/jobs", "#jobs-body tr"), ("#/job/" + job_id, "#job-image[data-aov]"),
                     ("#/submit", "#submit-form"), ("#/scenes", "#cache dl"),
                     ("#/compare?a=%s&b=%s" % (job_id, other), "#compare-figures"))
            for frag, ready in pages:
                p.open(frag)
                p.wait(frag, lambda: p.css(ready))
                time.sleep(0.3)
                p.no_sideways_scroll("%s at %s" % (frag, size))
                p.shot(frag.split("?")[0].strip("#/").split("/")[0] or "jobs")
                p.console_errors()
        figures = p.css("#compare-figures").text
        check("relMSE" in figures and "Worst 8×8 block" in figures, "compare numbers: " + figures)

        # Scenes & cache: empty the cache, then drop the scene (two clicks each, no dialog).
        p.open("#/scenes")
        p.wait("the cache figures", lambda: p.css("#cache dl"))
        check(daemon.get("/v1/cache").json()["entries"] > 0, "the cache holds clouds")
        for _ in range(2):
            p.css("#empty-cache").click()
        p.wait("an empty cache", lambda: daemon.get("/v1/cache").json()["entries"] == 0)
        p.wait("the figures after emptying", lambda: p.css("#cache dd").text == "0")
        delete = "#scenes tr[data-id='%s'] button" % scene
        for _ in range(2):
            p.css(delete).click()
        p.wait("the scene gone", lambda: daemon.get("/v1/scenes").json()["scenes"] == [])
        p.wait("the scene off the page", lambda: not p.all("#scenes tr[data-id='%s']" % scene))
        p.console_errors()
    finally:
        driver.quit()
        daemon.stop()


def token_flow(args, workdir, shots):
    token = "dashboard-test-token-4f1c"
    tf = os.path.join(workdir, "token.txt")
    with open(tf, "w") as f:
        f.write(token + "\n")
    daemon = Daemon(args.pbgid, workdir, ["--token-file", tf], name="token").start()
    driver = browser(*SIZES["phone"])
    p = Page(driver, daemon, shots)
    try:
        # The API refuses a request without the token; the page shows only the login.
        try:
            urllib.request.urlopen(daemon.url("/v1/jobs"), timeout=10)
            raise TestFailure("GET /v1/jobs without the token was answered")
        except urllib.error.HTTPError as e:
            check(e.code == 401, "without the token: %d" % e.code)
        p.open("#/jobs")
        p.wait("the login page", lambda: p.css("#login").is_displayed())
        check(not p.css("#nav").is_displayed(), "no nav before logging in")
        check(not p.all("#jobs"), "no job list before logging in")
        p.shot("login")
        p.css("#token").send_keys("wrong")
        p.css("#login button[type=submit]").click()
        p.wait("the refusal", lambda: "not accepted" in p.css("#login-error").text)
        p.css("#token").clear()
        p.css("#token").send_keys(token)
        p.css("#login button[type=submit]").click()
        p.wait("the job list", lambda: p.css("#jobs"))
        # With the token the event stream works too: a job submitted now appears live.
        scene_req = urllib.request.Request(
            daemon.url("/v1/scenes"), method="POST",
            data=open(os.path.join(args.source, "examples", "cornell.gltf"), "rb").read(),
            headers={"Content-Type": "model/gltf+json", "Authorization": "Bearer " + token})
        scene = json.load(urllib.request.urlopen(scene_req, timeout=30))["id"]
        job_req = urllib.request.Request(
            daemon.url("/v1/jobs"), method="POST",
            data=json.dumps({"scene": scene, "width": 32, "height": 32,
                             "settings": {"preset": "draft"}}).encode(),
            headers={"Content-Type": "application/json", "Authorization": "Bearer " + token})
        job = json.load(urllib.request.urlopen(job_req, timeout=30))["id"]
        p.wait("the job in the live list",
               lambda: p.css("#jobs-body tr[data-id='%s']" % job).get_attribute("data-state") == "completed")
        # The token is asked once: a reload goes straight to the list.
        driver.refresh()
        p.wait("the list after a reload", lambda: p.css("#jobs-body tr[data-id='%s']" % job))
        p.shot("jobs_token")
        p.css("#logout").click()
        p.wait("the login page after logging out", lambda: p.css("#login"))
        p.console_errors()
    finally:
        driver.quit()
        daemon.stop()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbgid", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--screenshots", help="write screenshots here")
    ap.add_argument("test", choices=["jobs", "token", "all"], nargs="?", default="all")
    args = ap.parse_args()
    args.source = os.path.abspath(args.source)
    require_browser()
    if args.screenshots:
        os.makedirs(args.screenshots, exist_ok=True)
    workdir = tempfile.mkdtemp(prefix="pbgi-browser-")
    ok = False
    try:
        t0 = time.time()
        if args.test in ("jobs", "all"):
            job_flow(args, workdir, args.screenshots)
        if args.test in ("token", "all"):
            token_flow(args, workdir, args.screenshots)
        log("PASS (%.1f s)" % (time.time() - t0))
        ok = True
    finally:
        if ok:
            shutil.rmtree(workdir, ignore_errors=True)
        else:
            log("kept", workdir)


if __name__ == "__main__":
    try:
        main()
    except TestFailure as e:
        print("FAIL:", e, flush=True)
        sys.exit(1)
