#!/usr/bin/env python3
"""Converts Xvfb's frame buffer dump (XWD, 24/32-bit TrueColor, as `Xvfb -fbdir` writes it)
to PNG with the project's own PNG writer:  .venv/bin/python xwd_to_png.py Xvfb_screen0 out.png"""

import struct
import sys

import numpy as np

from hand_orientation.viz import save_png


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
    save_png(dst, px[:, :, [2, 1, 0]] if byte_order == 0 else px[:, :, [1, 2, 3]])


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
