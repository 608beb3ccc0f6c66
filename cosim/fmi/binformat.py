"""Windows (PE) and macOS (Mach-O) shared libraries: is one whole, and a universal Mach-O
from single-architecture ones.

The build checks an FMU's binaries before it reuses the FMU (integrity.py): a library cut
short keeps its magic but loses the end of its last section, which these checks see. The
universal file is the layout Apple's lipo writes (a big-endian fat header, then each slice
at an offset aligned to 2^14 bytes, as arm64 needs); it is written here because no pip
package writes one, and lief reads it back in tests/test_fmi_platforms.py.
"""
from __future__ import annotations

import struct

FAT_MAGIC = 0xCAFEBABE
MH_MAGIC_64 = 0xFEEDFACF
LC_SEGMENT_64 = 0x19
SLICE_ALIGN = 14          # log2 of the slice alignment (16 KiB pages on arm64)


def whole_pe(data: bytes) -> bool:
    """A PE image whose every section's raw data lies inside it."""
    if len(data) < 0x40 or data[:2] != b"MZ":
        return False
    pe, = struct.unpack_from("<I", data, 0x3C)
    if pe + 24 > len(data) or data[pe:pe + 4] != b"PE\0\0":
        return False
    nsec, = struct.unpack_from("<H", data, pe + 6)
    opt, = struct.unpack_from("<H", data, pe + 20)
    table = pe + 24 + opt
    if nsec == 0 or table + 40 * nsec > len(data):
        return False
    for i in range(nsec):
        size, ptr = struct.unpack_from("<II", data, table + 40 * i + 16)
        if ptr + size > len(data):
            return False
    return True


def _whole_thin(data: bytes) -> bool:
    if len(data) < 32 or struct.unpack_from("<I", data, 0)[0] != MH_MAGIC_64:
        return False
    ncmds, sizeofcmds = struct.unpack_from("<II", data, 16)
    if 32 + sizeofcmds > len(data):
        return False
    off, seen = 32, 0
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, off)
        if size < 8 or off + size > 32 + sizeofcmds:
            return False
        if cmd == LC_SEGMENT_64:
            fileoff, filesize = struct.unpack_from("<QQ", data, off + 40)
            if fileoff + filesize > len(data):
                return False
            seen += 1
        off += size
    return seen > 0


def macho_slices(data: bytes) -> list[bytes]:
    """The single-architecture images in a Mach-O file (one for a thin file)."""
    if len(data) >= 8 and struct.unpack_from(">I", data, 0)[0] == FAT_MAGIC:
        n, = struct.unpack_from(">I", data, 4)
        out = []
        for i in range(n):
            _, _, off, size, _ = struct.unpack_from(">iiIII", data, 8 + 20 * i)
            out.append(data[off: off + size] if off + size <= len(data) else b"")
        return out
    return [data]


MH_MAGIC_32 = 0xFEEDFACE


def whole_macho(data: bytes) -> bool:
    """A Mach-O (thin or universal) whose every slice lies inside it and whose 64-bit slices'
    segments do (a 32-bit slice, as in other tools' older FMUs, is not looked into)."""
    slices = macho_slices(data)
    if not slices or any(len(s) < 4 for s in slices):
        return False
    magic = [struct.unpack_from("<I", s, 0)[0] for s in slices]
    return all(m == MH_MAGIC_32 or (m == MH_MAGIC_64 and _whole_thin(s))
               for m, s in zip(magic, slices))


def universal(thin: list[bytes]) -> bytes:
    """One universal Mach-O holding the thin 64-bit images `thin`, in the order given."""
    if len(thin) == 1:
        return thin[0]
    align = 1 << SLICE_ALIGN
    header = struct.pack(">II", FAT_MAGIC, len(thin))
    offset = align
    entries, body = [], b""
    for image in thin:
        if not _whole_thin(image):
            raise ValueError("universal(): an input is not a whole 64-bit Mach-O image")
        cputype, subtype = struct.unpack_from("<iI", image, 4)
        entries.append(struct.pack(">iiIII", cputype, subtype & 0x00FFFFFF, offset,
                                   len(image), SLICE_ALIGN))
        pad = offset - (align + len(body))
        body += b"\0" * pad + image
        offset = -(-(offset + len(image)) // align) * align
    head = header + b"".join(entries)
    return head + b"\0" * (align - len(head)) + body
