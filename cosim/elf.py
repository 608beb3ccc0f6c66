"""Is a shared library whole? A 64-bit ELF image whose section headers all lie inside it: a
file cut short passes the magic but not this. Used wherever a library is trusted before it
is loaded: the compiled kernel and fast-call caches (cosim.master) and the binaries inside
FMUs (cosim.fmi.integrity)."""
from __future__ import annotations

import os
import struct
from pathlib import Path


def whole_elf(head: bytes, size: int) -> bool:
    """`head`: the file's first 64 bytes (or more); `size`: its length in bytes."""
    if len(head) < 64 or head[:4] != b"\x7fELF" or head[4] != 2:
        return False
    e_shoff, = struct.unpack_from("<Q", head, 0x28)
    e_shentsize, e_shnum = struct.unpack_from("<HH", head, 0x3A)
    return 0 < e_shoff and e_shoff + e_shentsize * e_shnum <= size


def whole_elf_file(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            head = f.read(64)
            size = os.fstat(f.fileno()).st_size
    except OSError:
        return False
    return whole_elf(head, size)
