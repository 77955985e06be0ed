"""The Python encoding of docs/protocol.md: the documented dumps, and malformed frames."""

import math
import os
import re
import unittest

from shoal_node import protocol as p

DOC = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "protocol.md")


def documented(name):
    doc = open(DOC, encoding="utf-8").read()
    block = doc[doc.index(f"<!-- example: {name} -->"):].split("```")[1]
    return bytes(int(h, 16) for h in block.split())


class DocumentedFrames(unittest.TestCase):
    def test_hello(self):
        self.assertEqual(p.frame(p.HELLO, 2, p.encode_hello(p.CONTROLLER)), documented("hello"))

    def test_reply(self):
        r = p.Reply(5, heading_speed=(0.25, 0.5), gamma=2.0, v_c=-0.125,
                    cross_track_error_m=0.5, along_track_m=2.0,
                    messages=[p.Message.coordination(0.5, 2.0, 0.375)])
        self.assertEqual(p.frame(p.REPLY, 2, p.encode_reply(r)), documented("reply"))

    def test_tick_round_trip_and_sizes(self):
        msg = p.MESSAGE.pack(p.COORDINATION, 0, 1.0, 2.0, 0.5, 0.0, 0.0)
        body = p.TICK_FIXED.pack(7, 0.7, *([0.0] * 8), 1, 0) + p.INBOX_STAMPS.pack(1, 3, 0.1, 0.4) + msg
        t = p.decode_tick(body)
        self.assertEqual((t.tick, len(t.inbox), t.inbox[0].src), (7, 1, 1))
        self.assertEqual(t.inbox[0].message, p.Message(p.COORDINATION, (1.0, 2.0, 0.5)))
        self.assertEqual((p.HEADER.size, p.MESSAGE.size, p.WELCOME_BODY.size, p.TICK_FIXED.size,
                          p.REPLY_FIXED.size), (16, 48, 80, 88, 128))


class MalformedFrames(unittest.TestCase):
    def test_errors_are_sentences(self):
        with self.assertRaisesRegex(p.ProtocolError, "shorter than its 16-byte header"):
            p.parse_frame(b"junk")
        with self.assertRaisesRegex(p.ProtocolError, "magic"):
            p.parse_frame(b"XXXX" + bytes(12))
        with self.assertRaisesRegex(p.ProtocolError, "version 2, this side speaks version 1"):
            p.check_version(2, "Shoal")
        with self.assertRaisesRegex(p.ProtocolError, "unknown message kind 9"):
            p._message(p.MESSAGE.pack(9, 0, *([0.0] * 5)), 0)
        with self.assertRaisesRegex(p.ProtocolError, "neither a command nor a truth"):
            p.encode_reply(p.Reply(0))
        self.assertTrue(math.isnan(p.Reply(0).gamma))


if __name__ == "__main__":
    unittest.main()
