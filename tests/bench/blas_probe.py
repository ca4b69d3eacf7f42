"""Which BLAS this process really runs, for the PyTorch peers' reports (torch_td3bc_step.py,
torch_hipode_step.py): the BLAS libraries mapped into the process (/proc/self/maps), and for OpenBLAS
the core its dynamic dispatch picked (openblas_get_corename: e.g. Haswell, Zen, SkylakeX) and its
build (openblas_get_config). Forcing OPENBLAS_CORETYPE to a core the CPU lacks (SkylakeX without
AVX-512) kills the process with SIGILL; left unset, OpenBLAS picks from CPUID."""
import ctypes
import os


def blas_in_use():
    try:
        with open("/proc/self/maps") as maps:
            paths = sorted({line.split()[-1] for line in maps
                            if "blas" in line.lower() and ".so" in line.split()[-1]})
    except OSError:
        paths = []
    info = {"libraries": paths, "openblas_core": "", "openblas_config": "",
            "openblas_coretype_env": os.environ.get("OPENBLAS_CORETYPE", "")}
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
            corename, config = lib.openblas_get_corename, lib.openblas_get_config
        except (OSError, AttributeError):
            continue  # not OpenBLAS (the reference BLAS, MKL): its path says which
        corename.restype = config.restype = ctypes.c_char_p
        info["openblas_core"], info["openblas_config"] = corename().decode(), config().decode()
        break
    return info
