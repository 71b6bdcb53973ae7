"""Drives gta1 serve with the official openai client, exactly as GTA1's agent does (system prompt with the
resized size, text then image_url, max_tokens=100, temperature=0). Usage: openai_client.py BASE_URL IMAGE"""
import base64
import math
import sys

from openai import OpenAI
from PIL import Image

LOCATOR = ("You are an expert UI element locator. Given a GUI image and a user's element description, provide the "
           "coordinates of the specified element as a single (x,y) point. The image resolution is height {height} "
           "and width {width}. For elements with area, return the center point.\n\nOutput the coordinate pair "
           "exactly:\n(x,y)")


def smart_resize(h, w, factor=28, min_pixels=3136, max_pixels=4096 * 2160):
    hb, wb = round(h / factor) * factor, round(w / factor) * factor
    if hb * wb > max_pixels:
        beta = math.sqrt(h * w / max_pixels)
        hb, wb = max(factor, math.floor(h / beta / factor) * factor), max(factor, math.floor(w / beta / factor) * factor)
    elif hb * wb < min_pixels:
        beta = math.sqrt(min_pixels / (h * w))
        hb, wb = math.ceil(h * beta / factor) * factor, math.ceil(w * beta / factor) * factor
    return hb, wb


base_url, image_path = sys.argv[1], sys.argv[2]
img = Image.open(image_path)
h, w = smart_resize(img.height, img.width)
b64 = base64.b64encode(open(image_path, "rb").read()).decode()
client = OpenAI(base_url=base_url, api_key="EMPTY")
messages = [
    {"role": "system", "content": LOCATOR.format(height=h, width=w)},
    {"role": "user", "content": [{"type": "text", "text": "the Save button"},
                                 {"type": "image_url", "image_url": {"url": f"data:image/png;base64,{b64}"}}]},
]
r = client.chat.completions.create(model="gta1", messages=messages, max_tokens=100, temperature=0, n=1)
print(f"content={r.choices[0].message.content}")
assert r.usage.total_tokens == r.usage.prompt_tokens + r.usage.completion_tokens
text = "".join(c.choices[0].delta.content or "" for c in
               client.chat.completions.create(model="gta1", messages=messages, max_tokens=100, temperature=0, stream=True))
print(f"stream={text}")
print(client.models.list().data[0].id)
