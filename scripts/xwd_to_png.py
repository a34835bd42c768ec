#!/usr/bin/env python3
"""Converts Xvfb's frame buffer dump (XWD, 24/32-bit TrueColor, as `Xvfb -fbdir` writes it)
to PNG with only numpy and zlib:  xwd_to_png.py Xvfb_screen0 out.png"""

import struct
import sys
import zlib

import numpy as np


def main(src, dst):
    data = open(src, "rb").read()
    fields = struct.unpack(">25I", data[:100])
    header_size, _version, _format, depth, width, height = fields[:6]
    byte_order, bits_per_pixel, bytes_per_line = fields[7], fields[11], fields[12]
    ncolors = fields[19]
    offset = header_size + ncolors * 12
    if bits_per_pixel != 32:
        sys.exit(f"{src}: {bits_per_pixel} bits per pixel (expected 32, depth {depth})")
    rows = np.frombuffer(data, dtype=np.uint8, count=bytes_per_line * height, offset=offset).reshape(height, bytes_per_line)
    px = rows[:, : width * 4].reshape(height, width, 4)
    rgb = px[:, :, [2, 1, 0]] if byte_order == 0 else px[:, :, [1, 2, 3]]
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(height))

    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    open(dst, "wb").write(png)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
