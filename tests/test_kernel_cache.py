"""numba's cached kernels of dem/ are deleted when any source file of dem/ changes (dem.kernel_cache): a kernel
inlines kernels of other files, which numba's own check of each function's file does not see."""

from dem.kernel_cache import PACKAGE, clear_stale_kernels, sources_hash


def package(tmp_path):
    """A package of two source files in two folders, with cached kernels and an ordinary byte-code file."""
    root = tmp_path / "pkg"
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "a.py").write_text("x = 1\n")
    (root / "sub" / "b.py").write_text("y = 2\n")
    for name in ("__pycache__/a.f-3.py311.nbi", "__pycache__/a.f-3.py311.1.nbc", "sub/__pycache__/b.g-1.py311.nbi"):
        (root / name).write_bytes(b"kernel")
    (root / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"byte code")
    return root


def kernels(root):
    return sorted(p.name for p in root.rglob("__pycache__/*.nb[ic]"))


def test_kernels_of_unknown_sources_are_deleted_and_the_sources_recorded(tmp_path):
    root = package(tmp_path)
    assert clear_stale_kernels(root) == 3
    assert kernels(root) == [] and (root / "__pycache__" / "a.cpython-311.pyc").exists()
    assert (root / "__pycache__" / "kernel-sources").read_text() == sources_hash(root)


def test_kernels_of_the_present_sources_are_kept(tmp_path):
    root = package(tmp_path)
    clear_stale_kernels(root)
    (root / "__pycache__" / "a.f-3.py311.nbi").write_bytes(b"kernel")  # compiled from these sources
    assert clear_stale_kernels(root) == 0
    assert kernels(root) == ["a.f-3.py311.nbi"]


def test_a_change_in_another_file_clears_every_kernel(tmp_path):
    root = package(tmp_path)
    clear_stale_kernels(root)
    (root / "__pycache__" / "a.f-3.py311.nbi").write_bytes(b"kernel")  # a's kernel, which inlines b's
    (root / "sub" / "b.py").write_text("y = 3\n")
    assert clear_stale_kernels(root) == 1
    assert kernels(root) == []


def test_importing_dem_recorded_its_present_sources():
    assert (PACKAGE / "__pycache__" / "kernel-sources").read_text() == sources_hash()
