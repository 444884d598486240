#!/usr/bin/env python3
"""Writes the small image seeds of fuzz/corpus/{png,pnm} (one of each kind the decoders read).

Usage: fuzz/tools/make_image_seeds.py fuzz/corpus
Only the standard library: PNG chunks are built by hand with zlib, so the seeds cover colour
types and bit depths that no other file in the repository has.
"""
import os
import struct
import sys
import zlib


def png_chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png(width, height, bit_depth, colour_type, rows, plte=None, trns=None, interlace=0):
    sig = b"\x89PNG\r\n\x1a\n"
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, interlace)
    raw = b"".join(b"\x00" + r for r in rows)  # filter type 0 on every row
    out = sig + png_chunk(b"IHDR", ihdr)
    if plte is not None:
        out += png_chunk(b"PLTE", plte)
    if trns is not None:
        out += png_chunk(b"tRNS", trns)
    out += png_chunk(b"IDAT", zlib.compress(raw, 9)) + png_chunk(b"IEND", b"")
    return out


def packed_rows(width, height, bits, value):
    per_byte = 8 // bits
    row_bytes = (width * bits + 7) // 8
    rows = []
    for y in range(height):
        acc = bytearray(row_bytes)
        for x in range(width):
            v = value(x, y) & ((1 << bits) - 1)
            acc[x // per_byte] |= v << (8 - bits * (x % per_byte + 1))
        rows.append(bytes(acc))
    return rows


def main(out):
    pngs = {
        "grey1_5x3.png": png(5, 3, 1, 0, packed_rows(5, 3, 1, lambda x, y: x + y)),
        "grey2_4x2.png": png(4, 2, 2, 0, packed_rows(4, 2, 2, lambda x, y: x)),
        "grey4_3x3.png": png(3, 3, 4, 0, packed_rows(3, 3, 4, lambda x, y: 5 * x + y)),
        "grey8_4x4.png": png(4, 4, 8, 0, [bytes(range(16 * y, 16 * y + 4)) for y in range(4)]),
        "grey16_3x2.png": png(3, 2, 16, 0, [struct.pack(">3H", 1, 300, 65535)] * 2),
        "rgb8_3x2.png": png(3, 2, 8, 2, [bytes([255, 0, 0, 0, 255, 0, 0, 0, 255])] * 2),
        "rgb16_2x2.png": png(2, 2, 16, 2, [struct.pack(">6H", 1, 2, 3, 65535, 0, 4)] * 2),
        "rgba8_2x2.png": png(2, 2, 8, 6, [bytes([1, 2, 3, 255, 4, 5, 6, 0])] * 2),
        "greya8_2x2.png": png(2, 2, 8, 4, [bytes([7, 255, 9, 0])] * 2),
        "palette_grey_4x2.png": png(4, 2, 2, 3, packed_rows(4, 2, 2, lambda x, y: x),
                                    plte=bytes([0, 0, 0, 85, 85, 85, 170, 170, 170, 255, 255, 255])),
        "palette_rgb_3x1.png": png(3, 1, 8, 3, [bytes([0, 1, 2])],
                                   plte=bytes([255, 0, 0, 0, 255, 0, 0, 0, 255]), trns=b"\x80"),
        "interlaced_rgb8_9x9.png": png(9, 9, 8, 2,
                                       [bytes((x * 28 + y) & 255 for x in range(27))
                                        for y in range(9)], interlace=1),
    }
    pnms = {
        "p5_3x2.pgm": b"P5\n3 2\n255\n" + bytes([0, 128, 255, 1, 2, 3]),
        "p5_comment_2x2.pgm": b"P5\n# a comment\n2 2\n# another\n100\n" + bytes([0, 50, 99, 100]),
        "p5_16bit_2x1.pgm": b"P5 2 1 65535\n" + struct.pack(">2H", 1, 65535),
        "p6_2x2.ppm": b"P6\n2 2\n255\n" + bytes(range(12)),
        "p6_16bit_1x1.ppm": b"P6\n1 1\n1000\n" + struct.pack(">3H", 0, 500, 1000),
        "pf_le_2x2.pfm": b"Pf\n2 2\n-1.0\n" + struct.pack("<4f", 0.5, 1.0, float("inf"), -2.0),
        "pf_be_2x1.pfm": b"Pf\n2 1\n1.0\n" + struct.pack(">2f", 3.25, 7.0),
        "PF_le_1x2.pfm": b"PF\n1 2\n-0.5\n" + struct.pack("<6f", 1, 2, 3, 4, 5, 6),
    }
    for folder, files in (("png", pngs), ("pnm", pnms)):
        os.makedirs(os.path.join(out, folder), exist_ok=True)
        for name, data in files.items():
            with open(os.path.join(out, folder, name), "wb") as f:
                f.write(data)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "fuzz/corpus")
