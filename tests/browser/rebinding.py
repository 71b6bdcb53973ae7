"""DNS rebinding in a real Chromium: the browser resolves evil.example to 127.0.0.1 (--host-resolver-rules, what
a rebinding DNS server does after the attacker's page has loaded), so a page at http://evil.example:PORT is
same-origin with gta1 on PORT and may read every answer unless gta1 checks Host.

Run by tests/browser.rs:
  rebinding.py --guarded URL --open URL --image PNG

`--guarded` is a server with the default host policy: the page under the attacker's name must get the 403
that names --allowed-host, and no answer. `--open` runs with --allowed-host '*' (the check switched off,
as every server was before the guard): there the same page reads a /v1/ground answer, which shows that the
first check can fail.
"""

import argparse
import base64
import json
import sys
import urllib.parse

from selenium import webdriver
from selenium.webdriver.chrome.service import Service


def check(cond, what):
    if not cond:
        raise AssertionError(what)
    print("ok:", what)


def driver(args):
    o = webdriver.ChromeOptions()
    o.binary_location = args.chromium
    for flag in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", "--host-resolver-rules=MAP evil.example 127.0.0.1"]:
        o.add_argument(flag)
    d = webdriver.Chrome(service=Service(executable_path=args.chromedriver), options=o)
    d.set_page_load_timeout(60)
    d.set_script_timeout(120)
    return d


def evil(base):
    port = urllib.parse.urlparse(base).port
    return f"http://evil.example:{port}"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--guarded", required=True)
    p.add_argument("--open", required=True)
    p.add_argument("--image", required=True)
    p.add_argument("--chromium", default="/usr/bin/chromium")
    p.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    args = p.parse_args()
    image = "data:image/png;base64," + base64.b64encode(open(args.image, "rb").read()).decode()
    d = driver(args)
    try:
        # The guarded server: the page under the attacker's name is refused, so no script of it runs.
        d.get(evil(args.guarded) + "/")
        text = d.find_element("tag name", "body").text
        check("--allowed-host" in text and "evil.example" in text, "the rebinding page gets the 403 naming --allowed-host")
        d.get(evil(args.guarded) + "/metrics")
        check("gta1_" not in d.page_source, "/metrics is not readable under the attacker's name")
        # Its own name still works: the playground loads at 127.0.0.1.
        d.get(args.guarded + "/")
        check("gta1" in d.title.lower() or d.find_elements("css selector", "input, textarea"),
              "the playground loads under 127.0.0.1")
        # Without the guard, the same page reads an answer: the attack this test guards against is real.
        d.get(evil(args.open) + "/")
        status, body = d.execute_async_script(
            """const [image, done] = arguments;
            fetch('/v1/ground', {method: 'POST', headers: {'Content-Type': 'application/json'},
                                 body: JSON.stringify({image, instruction: 'the Save button'})})
              .then(r => r.text().then(t => done([r.status, t]))).catch(e => done([0, String(e)]));""",
            image)
        check(status == 200 and "results" in json.loads(body), "with --allowed-host '*' the page reads /v1/ground")
        print("all rebinding checks passed")
    finally:
        d.quit()


if __name__ == "__main__":
    sys.exit(main())
