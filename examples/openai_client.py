"""Ask gta1 (or any OpenAI-compatible server running a GTA1 model, vLLM included) the way GTA1's agent does, with
the official `openai` client, and turn the answer into a click in the screenshot's own pixels.

    pip install openai pillow
    python examples/openai_client.py http://127.0.0.1:8000/v1 screenshot.png "the Save button"

The three things a chat client must get right, all done here: the system prompt exactly as the model was
trained on it (with the size of the image the model sees), that size computed as the server resizes (Qwen2.5-VL's
smart_resize: multiples of 28 within the pixel budget), and the answer mapped from that size back to the
screenshot's. The image goes before the text, so a second instruction on the same screenshot reuses the
screenshot's prefix in gta1's cache (send the same x-session-id).
"""
import base64
import math
import os
import re
import secrets
import sys

from openai import OpenAI
from PIL import Image

# prompts/gta1_locator.txt, byte for byte (line breaks included): the prompt GTA1-7B/32B/72B were trained on.
LOCATOR = (
    "You are an expert UI element locator. Given a GUI image and a user's element description, provide the "
    "coordinates of the specified element as a single (x,y) point. The image resolution is height {height} "
    "and width {width}. For elements with area, return the center point.\n\nOutput the coordinate pair "
    "exactly:\n(x,y)"
)
# The gta1-7b profile's pixel budget (models/gta1-7b.toml).
MIN_PIXELS, MAX_PIXELS = 3136, 4096 * 2160


def smart_resize(height, width, factor=28, min_pixels=MIN_PIXELS, max_pixels=MAX_PIXELS):
    """The size the model sees (Qwen2.5-VL's image processor; docs/qwen2_5_vl.md section 1)."""
    h, w = round(height / factor) * factor, round(width / factor) * factor
    if h * w > max_pixels:
        beta = math.sqrt(height * width / max_pixels)
        h = max(factor, math.floor(height / beta / factor) * factor)
        w = max(factor, math.floor(width / beta / factor) * factor)
    elif h * w < min_pixels:
        beta = math.sqrt(min_pixels / (height * width))
        h, w = math.ceil(height * beta / factor) * factor, math.ceil(width * beta / factor) * factor
    return h, w


def locate(client, image_path, instruction, session):
    """The native-pixel point for one instruction, or None when the answer holds no point."""
    width, height = Image.open(image_path).size
    rh, rw = smart_resize(height, width)
    with open(image_path, "rb") as f:
        b64 = base64.b64encode(f.read()).decode()
    r = client.chat.completions.create(
        model="gta1", max_tokens=32, temperature=0,
        extra_headers={"x-session-id": session},
        messages=[
            {"role": "system", "content": LOCATOR.format(height=rh, width=rw)},
            {"role": "user", "content": [
                {"type": "image_url", "image_url": {"url": f"data:image/png;base64,{b64}"}},
                {"type": "text", "text": instruction}]}])
    answer = r.choices[0].message.content
    m = re.search(r"\(\s*(-?\d+(?:\.\d+)?)\s*,\s*(-?\d+(?:\.\d+)?)\s*\)", answer)
    if not m:
        return answer, None
    # The answer is in resized pixels: scale each axis back to the screenshot's own.
    x, y = float(m.group(1)) * width / rw, float(m.group(2)) * height / rh
    return answer, (x, y)


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    base_url, image_path, instructions = sys.argv[1], sys.argv[2], sys.argv[3:]
    client = OpenAI(base_url=base_url, api_key=os.environ.get("GTA1_API_KEY", "EMPTY"))
    # One session for this screenshot's instructions, with a random part (the id is also a cache boundary).
    session = "shot-" + secrets.token_hex(8)
    for instruction in instructions:
        answer, point = locate(client, image_path, instruction, session=session)
        where = f"({point[0]:.0f}, {point[1]:.0f})" if point else "no point"
        print(f"{instruction}: {where}  [answer {answer!r}]")
