"""Summarises every RTPS datagram on `lo` until killed, one line each: monotonic time, source and
destination port, the sender's GUID prefix, and each submessage (DATA_FRAG seq/fragments/sample
size, HEARTBEAT first..last, GAP, ACKNACK base and missing, NACK_FRAG). Root, inside the
loopback-only namespace (tests/e2e/netns.sh); used by bench/frozen_reader.py --sniff.

    python bench/rtps_sniff.py OUT.txt
"""
import socket, struct, sys, time
out = open(sys.argv[1], "w", buffering=1 << 20)
s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(3))
s.setsockopt(socket.SOL_SOCKET, 33, 256 << 20)  # SO_RCVBUFFORCE
s.bind(("lo", 0))
buf = bytearray(70000)
def sn(b, o, le):
    hi, lo = struct.unpack_from("<iI" if le else ">iI", b, o)
    return (hi << 32) | lo
while True:
    n, addr = s.recvfrom_into(buf)
    if addr[2] == 4:  # outgoing copy
        continue
    b = memoryview(buf)[:n]
    if n < 14 + 20 + 8 + 20 or b[12:14] != b"\x08\x00":
        continue
    ihl = (b[14] & 15) * 4
    if b[14 + 9] != 17:
        continue
    u = 14 + ihl
    sport, dport = struct.unpack_from(">HH", b, u)
    r = u + 8
    if bytes(b[r:r+4]) != b"RTPS":
        continue
    prefix = bytes(b[r+8:r+20]).hex()
    o = r + 20
    parts = []
    while o + 4 <= n:
        sid, flags = b[o], b[o+1]
        le = flags & 1
        ln = struct.unpack_from("<H" if le else ">H", b, o + 2)[0]
        body = o + 4
        e = "<" if le else ">"
        try:
            if sid == 0x16:  # DATA_FRAG
                rid, wid = bytes(b[body+4:body+8]).hex(), bytes(b[body+8:body+12]).hex()
                seq = sn(b, body+12, le)
                fs, nf, fsz, ss = struct.unpack_from(e + "IHHI", b, body + 20)
                parts.append(f"DF w{wid} s{seq} f{fs}+{nf} ss{ss}")
            elif sid == 0x15:
                wid = bytes(b[body+8:body+12]).hex(); seq = sn(b, body+12, le)
                parts.append(f"D w{wid} s{seq} len{ln} fl{flags:x}")
            elif sid == 0x07:
                rid, wid = bytes(b[body:body+4]).hex(), bytes(b[body+4:body+8]).hex()
                parts.append(f"HB w{wid} r{rid} {sn(b, body+8, le)}..{sn(b, body+16, le)} c{struct.unpack_from(e+'I', b, body+24)[0]} fl{flags:x}")
            elif sid == 0x08:
                wid = bytes(b[body+4:body+8]).hex()
                st = sn(b, body+8, le); base = sn(b, body+16, le); nb = struct.unpack_from(e+"I", b, body+24)[0]
                parts.append(f"GAP w{wid} {st} base{base} nb{nb}")
            elif sid == 0x06:
                rid, wid = bytes(b[body:body+4]).hex(), bytes(b[body+4:body+8]).hex()
                base = sn(b, body+8, le); nb = struct.unpack_from(e+"I", b, body+16)[0]
                words = [struct.unpack_from(e+"I", b, body+20+4*k)[0] for k in range((nb+31)//32)]
                miss = [base + k for k in range(nb) if words[k//32] >> (31 - k % 32) & 1]
                parts.append(f"AN w{wid} r{rid} base{base} miss{miss[:12]}{'...' if len(miss)>12 else ''} n{len(miss)} fl{flags:x}")
            elif sid == 0x12:
                wid = bytes(b[body+4:body+8]).hex(); seq = sn(b, body+8, le)
                fb = struct.unpack_from(e+"II", b, body+16)
                parts.append(f"NF w{wid} s{seq} fbase{fb[0]} nb{fb[1]}")
            elif sid == 0x13:
                wid = bytes(b[body+4:body+8]).hex(); seq = sn(b, body+8, le)
                parts.append(f"HBF w{wid} s{seq} last{struct.unpack_from(e+'I', b, body+16)[0]}")
            elif sid == 0x0e:
                parts.append("DST " + bytes(b[body:body+12]).hex())
            elif sid == 0x09:
                pass
            else:
                parts.append(f"x{sid:02x}")
        except struct.error:
            parts.append("TRUNC")
        if ln == 0:
            break
        o = body + ln
    out.write(f"{time.monotonic():.4f} {sport} {dport} {prefix} n{n-r} | " + " ; ".join(parts) + "\n")
