#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Writes the seed frames of fuzz_corpus/ with an encoder independent of plugins/actuation/frame.cpp
(docs/actuation.md, frame format version 2); test_frame.cpp checks one_frame.bin and one_ack.bin
byte for byte against the C++ encoder.

    python3 tests/plugins/actuation/make_fuzz_corpus.py
"""
import os
import struct

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fuzz_corpus")


def crc16(data, crc=0xFFFF):
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor."""
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def frame(seq, session, tx_ms, validity_ms, left, right, main, brake, throttle, gear, flags, reason):
    body = bytes([0x21, 23]) + struct.pack(
        "<HHIH5HbBB", seq, session, tx_ms, validity_ms,
        *[round(v * 10000) for v in (left, right, main, brake, throttle)], gear, flags, reason)
    return bytes([0xA5]) + body + struct.pack("<H", crc16(body))


def ack(seq, session, safe, reason):
    body = bytes([0x22, 6]) + struct.pack("<HHBB", seq, session, safe, reason)
    return bytes([0xA5]) + body + struct.pack("<H", crc16(body))


def main():
    assert crc16(b"123456789") == 0x29B1
    files = {}
    # The worked example of docs/actuation.md.
    files["one_frame.bin"] = frame(7, 0x1234, 1000, 200, 1.0, 0.25, 1.0, 0.0, 0.5, 2, 0, 0)
    files["one_ack.bin"] = ack(7, 0x1234, 0, 0)
    stream = b""
    for i in range(20):
        if i < 5:  # start-up: latched safe, no_command
            stream += frame(i, 0x1234, 1000 + 50 * i, 200, 0, 0, 0, 1, 0, 0, 3, 1)
        else:
            stream += frame(i, 0x1234, 1000 + 50 * i, 200, 1, 1, 1, 0, 0.7, 1, 0, 0)
    files["stream.bin"] = stream
    good = frame(30, 9, 5, 200, 1, 1, 1, 0, 0.7, 1, 0, 0)
    bad = bytearray(good)
    bad[10] ^= 0x10
    files["corrupt_then_good.bin"] = bytes(bad) + good
    files["truncated.bin"] = good[:15] + good
    for name, data in files.items():
        with open(os.path.join(HERE, name), "wb") as f:
            f.write(data)


if __name__ == "__main__":
    main()
