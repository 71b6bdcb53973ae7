"""The smallest agent loop around gta1: take a screenshot, ask /v1/ground where the target is, click there.
A real agent's planner decides the instruction; here the instructions are given, one step each.

    python examples/agent_loop.py http://127.0.0.1:8000 --screenshot shot.png "the File menu" "the Save button"
    python examples/agent_loop.py http://127.0.0.1:8000 --capture --click "the File menu"

--screenshot FILE grounds on a file (every step sees the same picture); --capture takes a new screenshot each
step (`pip install pyautogui`, a desktop session); --click moves the mouse and clicks (pyautogui) instead of
printing. Each screenshot gets its own x-session-id (this agent's random id and a hash of its bytes): its second
instruction reuses its encoding on the server, and a gateway keeps it on one replica.
"""
import argparse
import hashlib
import os
import secrets
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ground import ground  # noqa: E402


def screenshot(args):
    if args.screenshot:
        return args.screenshot
    import pyautogui  # only for --capture and --click
    path = os.path.join(tempfile.mkdtemp(), "screen.png")
    pyautogui.screenshot(path)
    return path


def main():
    p = argparse.ArgumentParser(description="screenshot -> gta1 /v1/ground -> click")
    p.add_argument("base_url")
    p.add_argument("instructions", nargs="+")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--screenshot", help="ground on this file")
    src.add_argument("--capture", action="store_true", help="capture the screen each step (pyautogui)")
    p.add_argument("--click", action="store_true", help="click the point (pyautogui)")
    args = p.parse_args()
    # This agent's own random part: under gta1's default --cache-scope session the id is also a cache
    # boundary, which a bare hash of a screenshot (that another client may have too) would not be.
    agent = "agent-" + secrets.token_hex(8)
    for step, instruction in enumerate(args.instructions, 1):
        path = screenshot(args)
        with open(path, "rb") as f:
            session = f"{agent}-shot-" + hashlib.sha256(f.read()).hexdigest()[:16]
        r = ground(args.base_url, path, [instruction], session=session)["results"][0]
        if r["x"] is None:
            print(f"step {step}: {instruction!r}: no point (answer {r['raw']!r}); stopping")
            return 1
        x, y = round(r["x"]), round(r["y"])
        if args.click:
            import pyautogui
            pyautogui.click(x, y)
        print(f"step {step}: {instruction!r} -> click ({x}, {y}), confidence {r['confidence']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
