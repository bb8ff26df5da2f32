"""A minimal XDF 1.0 writer for tests (the layout LabRecorder writes; spec: the XDF format of the
Lab Streaming Layer): magic "XDF:", then chunks [length-size byte][length][tag u16][content]
with tags 1 FileHeader, 2 StreamHeader, 3 Samples, 4 ClockOffset, 6 StreamFooter."""

from __future__ import annotations

import struct

import numpy as np


def _varlen(n: int) -> bytes:
    if n < 256:
        return struct.pack("<BB", 1, n)
    if n < 1 << 32:
        return struct.pack("<BI", 4, n)
    return struct.pack("<BQ", 8, n)


def _chunk(tag: int, content: bytes) -> bytes:
    return _varlen(len(content) + 2) + struct.pack("<H", tag) + content


def write_xdf(path, streams) -> None:
    """streams: list of dicts name, type, t (n,) s, values (n, c) float32, srate (Hz)."""
    out = [b"XDF:", _chunk(1, b'<?xml version="1.0"?><info><version>1.0</version></info>')]
    for sid, s in enumerate(streams, start=1):
        v = np.asarray(s["values"], dtype="<f4")
        t = np.asarray(s["t"], dtype="<f8")
        head = (f'<?xml version="1.0"?><info><name>{s["name"]}</name><type>{s["type"]}</type>'
                f'<channel_count>{v.shape[1]}</channel_count>'
                f'<nominal_srate>{s.get("srate", 0)}</nominal_srate>'
                f'<channel_format>float32</channel_format><source_id>test{sid}</source_id>'
                f'<version>1.1</version><created_at>{t[0]:.6f}</created_at>'
                f'<uid>uid-{sid}</uid><session_id>default</session_id>'
                f'<hostname>localhost</hostname></info>')
        out.append(_chunk(2, struct.pack("<I", sid) + head.encode()))
        for k0 in range(0, len(t), 100):                  # LabRecorder writes in blocks
            body = bytearray(struct.pack("<I", sid))
            ks = range(k0, min(k0 + 100, len(t)))
            body += _varlen(len(ks))
            for k in ks:
                body += struct.pack("<Bd", 8, t[k]) + v[k].tobytes()
            out.append(_chunk(3, bytes(body)))
        out.append(_chunk(4, struct.pack("<Idd", sid, t[-1], 0.0)))
        foot = (f'<?xml version="1.0"?><info><first_timestamp>{t[0]:.6f}</first_timestamp>'
                f'<last_timestamp>{t[-1]:.6f}</last_timestamp>'
                f'<sample_count>{len(t)}</sample_count></info>')
        out.append(_chunk(6, struct.pack("<I", sid) + foot.encode()))
    with open(path, "wb") as f:
        f.write(b"".join(out))
