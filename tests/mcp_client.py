"""A scripted MCP session with the official Python SDK (PyPI `mcp`, 2.x), for tests/mcp.rs.

    mcp_client.py SCREENSHOT WIDE NOT_AN_IMAGE --stdio GTA1 ARG...     # gta1 mcp as a child process
    mcp_client.py SCREENSHOT WIDE NOT_AN_IMAGE --url URL [--key KEY]   # /mcp on gta1 serve

Lists the tools, then calls them: by path, by data URL with two instructions, failures (a missing file, a
file that is no image, neither image nor screen, the screen), then a good call again and ground_annotated
(on WIDE, a screenshot wider than the picture it answers).
Prints one JSON object on stdout: the tools and, per call, its arguments, isError, texts, structured content
and images (as their PNG size). The Rust test judges it.
"""

import asyncio
import base64
import json
import os
import struct
import sys

import mcp
from mcp.client.stdio import StdioServerParameters


def png_size(data: bytes):
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return struct.unpack(">II", data[16:24])


async def session(client, shot, wide, not_image):
    with open(shot, "rb") as f:
        data_url = "data:image/png;base64," + base64.b64encode(f.read()).decode()
    out = {"tools": [], "calls": []}
    tools = await client.list_tools()
    for t in tools.tools:
        out["tools"].append(
            {"name": t.name, "input": t.input_schema, "output": t.output_schema}
        )
    calls = [
        ("ground", {"image": shot, "instruction": "the Save button"}),
        ("ground", {"image": data_url, "instructions": ["the Save button", "the Cancel button"]}),
        ("ground", {"image": "/no/such/screenshot.png", "instruction": "the Save button"}),
        ("ground", {"image": not_image, "instruction": "the Save button"}),
        ("ground", {"instruction": "the Save button"}),
        ("ground", {"screen": True, "instruction": "the Save button"}),
        ("ground", {"image": shot, "instruction": "the Save button"}),
        ("ground_annotated", {"image": wide, "instruction": "the Save button"}),
    ]
    for name, args in calls:
        r = await client.call_tool(name, args)
        call = {
            "name": name,
            "args": {k: (v[:40] if isinstance(v, str) else v) for k, v in args.items()},
            "is_error": bool(r.is_error),
            "texts": [c.text for c in r.content if c.type == "text"],
            "images": [
                list(png_size(base64.b64decode(c.data))) for c in r.content if c.type == "image"
            ],
            "structured": r.structured_content,
        }
        out["calls"].append(call)
    return out


async def main():
    args = sys.argv[1:]
    shot, wide, not_image, mode = args[:4]
    if mode == "--stdio":
        # The whole environment (the SDK passes only a few variables by default): DISPLAY decides `screen`.
        target = StdioServerParameters(command=args[4], args=args[5:], env=dict(os.environ))
        async with mcp.Client(target) as client:
            out = await session(client, shot, wide, not_image)
    else:
        url = args[4]
        headers = {}
        if len(args) > 6 and args[5] == "--key":
            headers["authorization"] = "Bearer " + args[6]
        import httpx2
        from mcp.client.streamable_http import streamable_http_client

        async with httpx2.AsyncClient(headers=headers, timeout=120) as http:
            async with mcp.Client(streamable_http_client(url, http_client=http)) as client:
                out = await session(client, shot, wide, not_image)
    print(json.dumps(out))


asyncio.run(main())
