"""The ctypes layouts the writer filter reads (rmw_message_info_t, rmw_gid_t, rcutils_uint8_array_t) match the
installed rmw and rcutils headers: a C program compiled against them prints their sizes and offsets."""

from __future__ import annotations

import ctypes
import pathlib
import subprocess
import sys
import sysconfig

from sc_runtime import writer_filter as wf

C_PROGRAM = r"""
#include <stdio.h>
#include <stddef.h>
#include <rmw/types.h>
#include <rcutils/types/uint8_array.h>
int main(void) {
  printf("info %zu %zu %zu %zu %zu %zu %zu\n", sizeof(rmw_message_info_t),
         offsetof(rmw_message_info_t, source_timestamp), offsetof(rmw_message_info_t, received_timestamp),
         offsetof(rmw_message_info_t, publication_sequence_number),
         offsetof(rmw_message_info_t, reception_sequence_number), offsetof(rmw_message_info_t, publisher_gid),
         offsetof(rmw_message_info_t, from_intra_process));
  printf("gid %zu %zu %zu %d\n", sizeof(rmw_gid_t), offsetof(rmw_gid_t, implementation_identifier),
         offsetof(rmw_gid_t, data), RMW_GID_STORAGE_SIZE);
  printf("array %zu %zu %zu %zu %zu\n", sizeof(rcutils_uint8_array_t), offsetof(rcutils_uint8_array_t, buffer),
         offsetof(rcutils_uint8_array_t, buffer_length), offsetof(rcutils_uint8_array_t, buffer_capacity),
         offsetof(rcutils_uint8_array_t, allocator));
  return 0;
}
"""


def _include_dirs() -> list[str]:
    include = pathlib.Path(sys.prefix) / "include"  # the wheels' headers: include/<pkg>/<pkg>/...
    return [str(d) for d in sorted(include.iterdir()) if d.is_dir()]


def test_ctypes_layouts_match_the_installed_headers(tmp_path):
    assert (pathlib.Path(sys.prefix) / "include" / "rmw" / "rmw" / "types.h").is_file(), "rmw headers not installed"
    source = tmp_path / "layout.c"
    source.write_text(C_PROGRAM)
    binary = tmp_path / "layout"
    flags = [f"-I{d}" for d in _include_dirs()] + [f"-I{sysconfig.get_paths()['include']}"]
    subprocess.run(["cc", str(source), "-o", str(binary), *flags], check=True, capture_output=True, text=True)
    rows = {line.split()[0]: [int(v) for v in line.split()[1:]]
            for line in subprocess.run([str(binary)], check=True, capture_output=True, text=True).stdout.splitlines()}
    info, gid, array = wf._MessageInfo, wf._Gid, wf._Uint8Array
    assert rows["info"] == [ctypes.sizeof(info), info.source_timestamp.offset, info.received_timestamp.offset,
                            info.publication_sequence_number.offset, info.reception_sequence_number.offset,
                            info.publisher_gid.offset, info.from_intra_process.offset]
    assert rows["gid"] == [ctypes.sizeof(gid), gid.implementation_identifier.offset, gid.data.offset, wf.GID_SIZE]
    assert rows["array"] == [ctypes.sizeof(array), array.buffer.offset, array.buffer_length.offset,
                             array.buffer_capacity.offset, array.allocator.offset]
