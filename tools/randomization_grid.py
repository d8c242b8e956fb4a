#!/usr/bin/python3
"""One picture of what each visual randomisation level looks like: the first
frame of an episode of every task (rows) under every level (columns), from
rltsc_rollout, as one PNG.

  tools/randomization_grid.py OUT.png [--rollout PATH] [--side 128] [--strength 1] [--visual-seed 1]

The standard library only (zlib): a grid is a few PNGs read and one written.
"""

import argparse
import os
import struct
import subprocess
import sys
import tempfile
import zlib

TASKS = ["cartpole_swingup", "reacher_easy", "finger_spin", "cheetah_run", "walker_walk", "ball_in_cup_catch"]
LEVELS = ["none", "color_easy", "color_hard", "camera", "lights", "textures", "all"]


def read_png(path):
    """8-bit RGB, non-interlaced (what rltsc_sim writes): (width, height, rows of bytes)."""
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("%s is not a PNG" % path)
    position, idat, header = 8, b"", None
    while position < len(data):
        length, kind = struct.unpack(">I4s", data[position:position + 8])
        body = data[position + 8:position + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        position += 12 + length
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour != 2 or interlace != 0:
        raise ValueError("%s: only 8-bit RGB non-interlaced PNGs are read" % path)
    raw = zlib.decompress(idat)
    stride, rows, previous = 3 * width, [], bytearray(3 * width)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        row = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            left = row[x - 3] if x >= 3 else 0
            up = previous[x]
            corner = previous[x - 3] if x >= 3 else 0
            if kind == 1:
                row[x] = (row[x] + left) & 255
            elif kind == 2:
                row[x] = (row[x] + up) & 255
            elif kind == 3:
                row[x] = (row[x] + (left + up) // 2) & 255
            elif kind == 4:
                guess = left + up - corner
                near = min((abs(guess - left), 0, left), (abs(guess - up), 1, up), (abs(guess - corner), 2, corner))
                row[x] = (row[x] + near[2]) & 255
        rows.append(bytes(row))
        previous = row
    return width, height, rows


def write_png(path, width, height, rows):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff)
    raw = b"".join(b"\x00" + row for row in rows)
    with open(path, "wb") as out:
        out.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
                  chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out")
    parser.add_argument("--rollout", default="rltsc_rollout")
    parser.add_argument("--side", type=int, default=128)
    parser.add_argument("--strength", default="1")
    parser.add_argument("--visual-seed", default="1")
    parser.add_argument("--gap", type=int, default=2)
    args = parser.parse_args()
    side, gap = args.side, args.gap
    width = len(LEVELS) * side + (len(LEVELS) - 1) * gap
    height = len(TASKS) * side + (len(TASKS) - 1) * gap
    canvas = [bytearray(b"\xff" * (3 * width)) for _ in range(height)]
    with tempfile.TemporaryDirectory() as scratch:
        for row, task in enumerate(TASKS):
            for column, level in enumerate(LEVELS):
                folder = os.path.join(scratch, task + "_" + level)
                subprocess.run([args.rollout, "--task", task, "--randomize", level, "--strength", args.strength,
                                "--visual-seed", args.visual_seed, "--policy", "zero", "--save-frames", folder,
                                "--frame-every", "100000", "--width", str(side), "--height", str(side)],
                               check=True, stdout=subprocess.DEVNULL)
                w, h, pixels = read_png(os.path.join(folder, "ep000_step0000.png"))
                assert (w, h) == (side, side)
                top, left = row * (side + gap), column * (side + gap)
                for y in range(side):
                    canvas[top + y][3 * left:3 * (left + side)] = pixels[y]
    write_png(args.out, width, height, [bytes(r) for r in canvas])
    print("%s: %d tasks (rows: %s) x %d levels (columns: %s), strength %s, visual seed %s" %
          (args.out, len(TASKS), " ".join(TASKS), len(LEVELS), " ".join(LEVELS), args.strength,
           args.visual_seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
