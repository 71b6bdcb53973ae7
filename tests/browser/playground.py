"""The playground page and the HTML bench report in a real Chromium, driven through WebDriver (selenium,
pointed at the system chromedriver explicitly so that Selenium Manager never tries to download one).

Run by tests/browser.rs:
  playground.py --base URL --keyed-base URL --key KEY --image PNG --not-image FILE --report DIR --screenshot OUT

Every check compares the page with the API itself: marker positions (the page's own coordinates, mapped back to
the screenshot's pixels) against /v1/ground for the same inputs, error text against the API's message, report
table cells against report.json.
"""

import argparse
import atexit
import base64
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

from selenium import webdriver
from selenium.common.exceptions import NoAlertPresentException
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import Select, WebDriverWait

XSS = "<img src=x onerror=alert(1)>"


def check(cond, what):
    if not cond:
        raise AssertionError(what)
    print("ok:", what)


def api_ground(base, image_bytes, instruction, key=None, zoom=None):
    body = {"image": "data:image/png;base64," + base64.b64encode(image_bytes).decode(), "instruction": instruction}
    if zoom:
        body["zoom"] = zoom
    body = json.dumps(body).encode()
    req = urllib.request.Request(base + "/v1/ground", data=body, headers={"Content-Type": "application/json"})
    if key:
        req.add_header("Authorization", "Bearer " + key)
    try:
        with urllib.request.urlopen(req, timeout=120) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def scratch(prefix):
    """A temporary folder removed when the script exits."""
    d = tempfile.mkdtemp(prefix=prefix)
    atexit.register(shutil.rmtree, d, ignore_errors=True)
    return d


def driver(args):
    o = webdriver.ChromeOptions()
    o.binary_location = args.chromium
    for flag in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", "--window-size=1400,900",
                 "--user-data-dir=" + scratch("gta1-chromium-")]:
        o.add_argument(flag)
    d = webdriver.Chrome(service=Service(executable_path=args.chromedriver), options=o)
    d.set_page_load_timeout(60)
    return d


def wait(d, cond, what, timeout=120):
    try:
        return WebDriverWait(d, timeout, poll_frequency=0.1).until(lambda _: cond())
    except Exception as e:
        raise AssertionError("timed out waiting for " + what) from e


def answers_done(d, n):
    lis = d.find_elements(By.CSS_SELECTOR, "#answers li")
    return len(lis) >= n and "pending" not in lis[n - 1].get_attribute("class")


MAP_BACK = """
const m = document.querySelector('.marker[data-index="' + arguments[0] + '"]');
const img = document.getElementById('shot');
const r = m.getBoundingClientRect(), i = img.getBoundingClientRect();
return {x: (r.left + r.width / 2 - i.left) / i.width * img.naturalWidth,
        y: (r.top + r.height / 2 - i.top) / i.height * img.naturalHeight,
        px: img.naturalWidth / i.width};
"""


def assert_markers(d, expected, what):
    for n, (x, y) in expected.items():
        p = d.execute_script(MAP_BACK, n)
        tol = max(1.0, p["px"]) + 0.5
        check(math.hypot(p["x"] - x, p["y"] - y) <= tol,
              f"{what}: marker {n} at ({p['x']:.2f}, {p['y']:.2f}) is the API's ({x}, {y}) within {tol:.2f} px")


def ground_in_page(d, text, n):
    box = d.find_element(By.ID, "instruction")
    box.send_keys(text)
    box.send_keys(Keys.ENTER)
    wait(d, lambda: answers_done(d, n), f"answer {n}")


def same_origin(d, base, what):
    names = d.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    names.append(d.current_url)
    bad = [n for n in names if not (n.startswith(base + "/") or n.startswith("blob:") or n.startswith("data:"))]
    check(not bad, f"{what}: every request went to {base} ({len(names)} entries; others: {bad})")


def playground(args, d):
    image = open(args.image, "rb").read()
    d.get(args.base + "/")
    wait(d, lambda: d.find_element(By.ID, "model").text.startswith("model: ") and "…" not in
         d.find_element(By.ID, "model").text, "the model line")
    check("profile: gta1-7b" in d.find_element(By.ID, "model").text, "the page names the model and profile")
    check("cpu" in d.find_element(By.ID, "compute").text, "the page names the compute")
    d.find_element(By.ID, "file").send_keys(os.path.abspath(args.image))
    wait(d, lambda: "loaded" in d.find_element(By.ID, "canvas").get_attribute("class"), "the screenshot")

    first, second = "click the blue Save button", "open the File menu"
    ground_in_page(d, first, 1)
    ground_in_page(d, second, 2)
    ground_in_page(d, XSS, 3)

    expected = {}
    for n, text in [(1, first), (2, second), (3, XSS)]:
        status, r = api_ground(args.base, image, text)
        check(status == 200, f"/v1/ground answers {text!r}")
        res = r["results"][0]
        marker = d.find_element(By.CSS_SELECTOR, f'.marker[data-index="{n}"]')
        check(float(marker.get_attribute("data-x")) == res["x"] and float(marker.get_attribute("data-y")) == res["y"],
              f"marker {n} carries the API's point ({res['x']}, {res['y']})")
        expected[n] = (res["x"], res["y"])
        sizes = d.find_element(By.ID, "sizes").text
        check(f"{r['original']['width']}×{r['original']['height']}" in sizes and
              f"{r['resized']['width']}×{r['resized']['height']}" in sizes, "native and resized sizes shown")
    assert_markers(d, expected, "fitted")

    cache = [li.find_element(By.CSS_SELECTOR, ".cache").get_attribute("data-reused")
             for li in d.find_elements(By.CSS_SELECTOR, "#answers li")]
    check(cache[0] == "false" and cache[1] == "true", f"the second instruction reused the encoding ({cache})")
    li1 = d.find_elements(By.CSS_SELECTOR, "#answers li")[0].text
    check("vision" in li1 and "prefill" in li1 and "decode" in li1, "timings shown")

    third = d.find_elements(By.CSS_SELECTOR, "#answers li")[2]
    check(XSS in third.find_element(By.CSS_SELECTOR, ".title").text, "the XSS instruction is shown literally")
    check(not d.find_elements(By.CSS_SELECTOR, "#answers img, #markers img"), "no element made from the instruction")
    try:
        d.switch_to.alert
        raise AssertionError("an alert ran")
    except NoAlertPresentException:
        print("ok: no script ran from the instruction")

    # Click an answer: its marker is highlighted.
    d.find_elements(By.CSS_SELECTOR, "#answers li")[0].click()
    check("active" in d.find_element(By.CSS_SELECTOR, '.marker[data-index="1"]').get_attribute("class"),
          "clicking an answer highlights its marker")

    # Zoom, pan and resize: the markers stay on their points.
    d.find_element(By.ID, "zoom-in").click()
    d.find_element(By.ID, "zoom-in").click()
    assert_markers(d, expected, "zoomed in")
    d.set_window_size(1000, 700)
    time.sleep(0.3)
    d.find_element(By.ID, "zoom-fit").click()
    assert_markers(d, expected, "resized and fitted")
    d.set_window_size(1400, 900)
    time.sleep(0.3)
    d.find_element(By.ID, "zoom-fit").click()

    # Copy as curl / Python: the snippets run and give the page's point.
    work = scratch("gta1-snippets-")
    shutil.copy(args.image, os.path.join(work, os.path.basename(args.image)))
    # The last request was the XSS instruction: the snippets must carry it intact.
    for kind, button in [("curl", "copy-curl"), ("python", "copy-python")]:
        d.find_element(By.ID, button).click()
        text = wait(d, lambda: d.find_element(By.ID, "snippet").get_attribute("textContent"), "the snippet")
        cmd = ["bash", "-c", text] if kind == "curl" else [sys.executable, "-c", text]
        out = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=120)
        check(out.returncode == 0, f"copy as {kind} runs ({out.stderr[-500:]})")
        got = json.loads(out.stdout) if kind == "curl" else None
        if kind == "curl":
            res = got["results"][0]
        else:
            res = eval(out.stdout, {"None": None, "True": True, "False": False})
        check((res["x"], res["y"]) == expected[3] and res["instruction"] == XSS,
              f"copy as {kind} gives the page's point for the same instruction")
    same_origin(d, args.base, "playground")

    # Take the README's screenshot with the two real instructions shown.
    d.find_elements(By.CSS_SELECTOR, "#answers li")[1].click()
    d.save_screenshot(args.screenshot)
    print("ok: screenshot", args.screenshot)

    # Zoom-in refinement: the page sends zoom and draws each step's crop where the API puts it.
    Select(d.find_element(By.ID, "refine")).select_by_value("2")
    ground_in_page(d, first, 4)
    status, r = api_ground(args.base, image, first, zoom={"depth": 2})
    check(status == 200, "/v1/ground answers with zoom")
    steps = r["results"][0]["zoom"]["steps"]
    check(len(steps) >= 2, f"the walk zoomed in ({r['results'][0]['zoom']['stopped']})")
    boxes = d.find_elements(By.CSS_SELECTOR, '.zoombox[data-index="4"]')
    check(len(boxes) == len(steps) - 1, f"one box per zoom step ({len(boxes)} for {len(steps)} steps)")
    canvas = d.find_element(By.ID, "canvas").rect
    w, h = r["original"]["width"], r["original"]["height"]
    for b, st in zip(boxes, steps[1:]):
        got = b.rect
        want_x = canvas["x"] + canvas["width"] * st["box"]["x1"] / w
        want_w = canvas["width"] * (st["box"]["x2"] - st["box"]["x1"]) / w
        check(abs(got["x"] - want_x) < 2 and abs(got["width"] - want_w) < 2,
              f"step {b.get_attribute('data-step')}'s box is where the API puts it")
    marker = d.find_element(By.CSS_SELECTOR, '.marker[data-index="4"]')
    check(float(marker.get_attribute("data-x")) == r["results"][0]["x"], "the marker is the last step's point")
    li4 = d.find_elements(By.CSS_SELECTOR, "#answers li")[3].text
    check("step 1: box" in li4, "the steps are listed")
    d.find_element(By.ID, "copy-curl").click()
    text = wait(d, lambda: d.find_element(By.ID, "snippet").get_attribute("textContent"), "the snippet")
    check('"zoom": {"depth": 2}' in text, "copy as curl carries zoom")
    Select(d.find_element(By.ID, "refine")).select_by_value("0")

    # Screen capture: headless Chromium has no screen or picker, so the browser's answer is stood in for:
    # a refusal must be said plainly, and a granted stream's frame becomes the screenshot.
    d.execute_script("""navigator.mediaDevices.getDisplayMedia =
        () => Promise.reject(new DOMException('Permission denied', 'NotAllowedError'));""")
    d.find_element(By.ID, "capture").click()
    wait(d, lambda: "Screen capture was refused" in d.find_element(By.ID, "error").text, "the refusal", timeout=30)
    check("Paste or drop a screenshot instead" in d.find_element(By.ID, "error").text, "screen capture refusal said")
    d.execute_script("""navigator.mediaDevices.getDisplayMedia = async () => {
        const c = document.createElement('canvas'); c.width = 320; c.height = 200;
        const g = c.getContext('2d'); g.fillStyle = '#3a6'; g.fillRect(0, 0, 320, 200);
        const s = c.captureStream(30);
        setInterval(() => { g.fillRect(0, 0, 1, 1); }, 20);
        return s; };""")
    d.find_element(By.ID, "capture").click()
    wait(d, lambda: d.find_element(By.ID, "sizes").text == "native 320×200", "the captured frame", timeout=30)
    check(d.execute_script("return document.getElementById('shot').naturalWidth") == 320,
          "the captured frame is the screenshot")

    # A bad image: the API's own message is shown.
    status, bad = api_ground(args.base, open(args.not_image, "rb").read(), "click")
    check(status == 400, "the API refuses the bad image with 400")
    d.find_element(By.ID, "file").send_keys(os.path.abspath(args.not_image))
    time.sleep(0.5)
    ground_in_page(d, "click", 1)
    shown = d.find_element(By.ID, "error").text
    check(bad["error"]["message"] in shown, f"the page shows the API's message ({shown!r})")


def keyed(args, d):
    d.get(args.keyed_base + "/")
    wait(d, lambda: d.find_element(By.ID, "keyform").is_displayed(), "the key form")
    check("API key" in d.find_element(By.ID, "error").text or d.find_element(By.ID, "error").text,
          "the 401 message is shown")
    d.find_element(By.ID, "key").send_keys(args.key)
    d.find_element(By.ID, "key").send_keys(Keys.ENTER)
    wait(d, lambda: d.find_element(By.ID, "model").text.startswith("model: ") and "…" not in
         d.find_element(By.ID, "model").text, "the model line with the key")
    check(d.execute_script("return sessionStorage.getItem('gta1-api-key')") == args.key,
          "the key is kept in the tab's session storage")
    check(d.execute_script("return localStorage.length") == 0, "nothing in local storage")
    d.find_element(By.ID, "file").send_keys(os.path.abspath(args.image))
    wait(d, lambda: "loaded" in d.find_element(By.ID, "canvas").get_attribute("class"), "the screenshot")
    ground_in_page(d, "click the blue Save button", 1)
    status, r = api_ground(args.keyed_base, open(args.image, "rb").read(), "click the blue Save button", args.key)
    check(status == 200, "/v1/ground with the key")
    assert_markers(d, {1: (r["results"][0]["x"], r["results"][0]["y"])}, "with --api-key")
    status, _ = api_ground(args.keyed_base, open(args.image, "rb").read(), "x")
    check(status == 401, "the API without the key is 401")
    same_origin(d, args.keyed_base, "keyed playground")


def report(args, d):
    rep = json.load(open(os.path.join(args.report, "report.json")))
    d.get("file://" + os.path.abspath(os.path.join(args.report, "report.html")))
    cells = d.execute_script("""
        const t = document.querySelector('table[data-table="0"]');
        const head = [...t.querySelectorAll('th')].map(e => e.textContent);
        const row = [...t.querySelectorAll('tbody tr')[0].querySelectorAll('td')].map(e => e.textContent);
        return {head, row};""")
    by = dict(zip(cells["head"], cells["row"]))
    slices = rep["slices"]["split/ui_type"]
    for col, value in by.items():
        if col.startswith("Avg (sample"):
            want = f"{rep['overall']['accuracy']:.1f}"
        elif col.startswith("Avg (cell"):
            accs = [s["accuracy"] for s in slices.values() if s["total"] > 0]
            want = f"{sum(accs) / len(accs):.1f}"
        else:
            split, ty = col.lower().split(" ")
            s = slices.get(f"{split}/{ty}")
            want = f"{s['accuracy']:.1f}" if s and s["total"] > 0 else "–"
        check(value == want, f"report.html {col} = {value}, report.json gives {want}")
    summary = d.find_element(By.ID, "summary").text
    o = rep["overall"]
    check(summary.startswith(f"{o['total']} samples, {o['correct']} correct"), "the summary matches report.json")
    bars = d.find_elements(By.CSS_SELECTOR, '.bars[data-dimension="split"] .bar .value')
    for b, (name, s) in zip(bars, sorted(rep["slices"]["split"].items())):
        check(b.text.startswith(f"{s['accuracy']:.1f}% ({s['correct']}/{s['total']})"), f"bar {name}")
    imgs = d.execute_script("return [...document.images].map(i => [i.getAttribute('src'), i.naturalWidth])")
    check(imgs and all(w > 0 for _, w in imgs) and all(src.startswith("gallery/") for src, _ in imgs),
          f"the thumbnails load from gallery/ ({len(imgs)})")
    check(d.execute_script("return document.scripts.length") == 0, "the report has no script")


def main():
    p = argparse.ArgumentParser()
    for a in ["base", "keyed-base", "key", "image", "not-image", "report", "screenshot"]:
        p.add_argument("--" + a, required=True)
    p.add_argument("--chromium", default="/usr/bin/chromium")
    p.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    args = p.parse_args()
    d = driver(args)
    try:
        playground(args, d)
        keyed(args, d)
        report(args, d)
    finally:
        d.quit()
    print("all browser checks passed")


if __name__ == "__main__":
    main()
