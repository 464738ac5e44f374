#!/usr/bin/env python3
"""Decode a PNG screenshot with the standard library only and judge whether pictures show.

Usage: png_stats.py SHOT.png [--min-colours N] [--min-picture F]

Prints the size, the number of distinct colours and the share of "picture pixels": pixels
darker than luminance 200 of 255. The report's chrome (light page, white cards, sparse text)
stays below 5 % of those, while its shadow and layer images, which are mostly dark, fill far
more (about 33 % of a 1200x1600 fixture screenshot, 3 % when every image is broken). Exits 1
when the screenshot looks blank: fewer colours than --min-colours or fewer picture pixels than
--min-picture.
"""

import argparse
import struct
import sys
import zlib

# Darker than this counts as picture, not page chrome.
PICTURE_LUMA = 200


def decode(path):
    """Return (width, height, channels, rows) for 8-bit gray/RGB/RGBA non-interlaced PNGs."""
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    width, height, depth, colour, _, _, interlace = header
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(colour)
    if depth != 8 or channels is None or interlace != 0:
        raise ValueError(f"unsupported PNG (depth {depth}, colour type {colour}, interlace {interlace})")
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(height):
        kind = raw[i]
        line = bytearray(raw[i + 1 : i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[x] = (line[x] + pred) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, channels, rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("png")
    ap.add_argument("--min-colours", type=int, default=64)
    ap.add_argument("--min-picture", type=float, default=0.10)
    args = ap.parse_args()
    try:
        width, height, channels, rows = decode(args.png)
    except (OSError, ValueError, zlib.error, TypeError) as e:
        print(f"png_stats: {args.png}: {e}")
        return 1
    colours = set()
    picture = 0
    for line in rows:
        for x in range(0, len(line), channels):
            px = line[x : x + min(channels, 3)]
            colours.add(px)
            luma = px[0] if len(px) < 3 else (299 * px[0] + 587 * px[1] + 114 * px[2]) // 1000
            picture += luma < PICTURE_LUMA
    share = picture / (width * height)
    print(f"{args.png}: {width}x{height}, {len(colours)} colours, picture pixels {share:.3f}")
    if len(colours) < args.min_colours or share < args.min_picture:
        print(
            f"png_stats: the screenshot looks blank (want at least {args.min_colours} colours "
            f"and {args.min_picture:.2f} picture pixels)"
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
