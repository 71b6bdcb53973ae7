"""Ground instructions on a screenshot with gta1's /v1/ground: the server builds the model's prompt, resizes the
screenshot and maps the answer back, so the points are in the screenshot's own pixels. Standard library only.

    python examples/ground.py http://127.0.0.1:8000 screenshot.png "the Save button" ["the File menu" ...]

With an API key: GTA1_API_KEY=... in the environment.
"""
import base64
import json
import mimetypes
import os
import sys
import urllib.error
import urllib.request


def ground(base_url, image_path, instructions, session=None):
    """POSTs one screenshot with its instructions; returns the parsed JSON answer."""
    mime = mimetypes.guess_type(image_path)[0] or "image/png"
    with open(image_path, "rb") as f:
        image = f"data:{mime};base64,{base64.b64encode(f.read()).decode()}"
    body = json.dumps({"image": image, "instructions": instructions}).encode()
    headers = {"content-type": "application/json"}
    if os.environ.get("GTA1_API_KEY"):
        headers["authorization"] = "Bearer " + os.environ["GTA1_API_KEY"]
    if session:
        # The same id for every request about one screenshot: the server reuses its encoding, and a gateway
        # keeps the requests on one replica.
        headers["x-session-id"] = session
    req = urllib.request.Request(base_url.rstrip("/") + "/v1/ground", data=body, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=600) as r:
            return json.load(r)
    except urllib.error.HTTPError as e:
        message = json.load(e).get("error", {}).get("message", "")
        sys.exit(f"gta1 answered {e.code}: {message}")


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    base_url, image_path, instructions = sys.argv[1], sys.argv[2], sys.argv[3:]
    answer = ground(base_url, image_path, instructions)
    size = answer["original"]
    for r in answer["results"]:
        if r["x"] is None:
            print(f"{r['instruction']}: no point in the answer {r['raw']!r}")
        else:
            print(f"{r['instruction']}: ({r['x']:.0f}, {r['y']:.0f}) in the {size['width']}x{size['height']} "
                  f"screenshot, confidence {r['confidence']:.2f}")
