"""ctypes bindings of libhipode_capi.so (common/python/capi/hipode_capi.h), found beside this
package (CMake copies both into build/python/), else at $HIPODE_CAPI_LIB."""
import ctypes
import os

_here = os.path.dirname(os.path.abspath(__file__))
_path = os.environ.get("HIPODE_CAPI_LIB") or os.path.join(_here, "libhipode_capi.so")
try:
    lib = ctypes.CDLL(_path)
except OSError as e:  # pragma: no cover - a build without the library
    raise ImportError(
        f"hipode: cannot load {_path} ({e}); build it (cmake --build build --target hipode_python) "
        "and put build/python on PYTHONPATH, or set HIPODE_CAPI_LIB") from None

c_float_p = ctypes.POINTER(ctypes.c_float)
c_uint8_p = ctypes.POINTER(ctypes.c_uint8)
c_int64_p = ctypes.POINTER(ctypes.c_int64)
c_int32_p = ctypes.POINTER(ctypes.c_int32)
P = ctypes.c_void_p
S = ctypes.c_char_p
u32, u64, i32, i64, f32, f64, c_int = (ctypes.c_uint32, ctypes.c_uint64, ctypes.c_int32, ctypes.c_int64,
                                       ctypes.c_float, ctypes.c_double, ctypes.c_int)


def _fn(name, restype, *argtypes):
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)
    return f


version = _fn("hipode_capi_version", c_int)
last_error = _fn("hipode_last_error", S)
participant_new = _fn("hipode_participant_new", P, S, u32, S, S, S)
participant_free = _fn("hipode_participant_free", None, P)
reader_new = _fn("hipode_reader_new", P, P, S, S, u32, u32, u32, f64)
reader_free = _fn("hipode_reader_free", None, P)
reader_poll = _fn("hipode_reader_poll", i64, P, i32)
reader_obs_dim = _fn("hipode_reader_obs_dim", u32, P)
reader_action_dim = _fn("hipode_reader_action_dim", u32, P)
reader_take = _fn("hipode_reader_take", i64, P, i64, c_float_p, c_float_p, c_float_p, c_float_p, c_uint8_p,
                  c_uint8_p, c_int64_p, c_int32_p, c_uint8_p, c_int32_p)
reader_writer_name = _fn("hipode_reader_writer_name", S, P, i32)
reader_done = _fn("hipode_reader_done", c_int, P)
reader_complete = _fn("hipode_reader_complete", c_int, P)
reader_settle = _fn("hipode_reader_settle", c_int, P, i32)
reader_report = _fn("hipode_reader_report", S, P)
writer_new = _fn("hipode_writer_new", P, P, S, S, c_int, S, u32, u32, u64)
writer_free = _fn("hipode_writer_free", None, P)
writer_describe = _fn("hipode_writer_describe", c_int, P, S, S, S, u64, u64, u32, c_float_p, c_float_p, f32, f32)
writer_publish = _fn("hipode_writer_publish", c_int, P, u32, c_float_p, c_float_p, c_float_p, c_float_p, c_uint8_p,
                     c_uint8_p, c_int64_p, c_int32_p)
writer_finish = _fn("hipode_writer_finish", c_int, P, c_int, S)
writer_wait_for_readers = _fn("hipode_writer_wait_for_readers", c_int, P, u32, i32)
writer_wait_for_complete_readers = _fn("hipode_writer_wait_for_complete_readers", i64, P, u32, i32)
writer_batches_published = _fn("hipode_writer_batches_published", u64, P)
writer_batches_resent = _fn("hipode_writer_batches_resent", u64, P)
status_new = _fn("hipode_status_new", P, P, S, S, S, S)
status_free = _fn("hipode_status_free", None, P)
status_update = _fn("hipode_status_update", c_int, P, c_int, S, u64, u64)
status_set_metric = _fn("hipode_status_set_metric", c_int, P, S, f64)
learner_report = _fn("hipode_learner_report", c_int, P, S, S, u64, u64, u64, f32, f32, f32, f32)
episode_new = _fn("hipode_episode_new", P, S)
episode_free = _fn("hipode_episode_free", None, P)
episode_dims = _fn("hipode_episode_dims", c_int, P, ctypes.POINTER(u32), ctypes.POINTER(u32), ctypes.POINTER(u32))
episode_reset = _fn("hipode_episode_reset", c_int, P, u64, c_float_p)
episode_step = _fn("hipode_episode_step", c_int, P, c_float_p, c_float_p, ctypes.POINTER(f64), ctypes.POINTER(c_int),
                   ctypes.POINTER(c_int))
normalized_score = _fn("hipode_normalized_score", f64, S, f64)
evaluation_seed = _fn("hipode_evaluation_seed", u64, u64, i64)
c_double_p = ctypes.POINTER(f64)
welch_t_test = _fn("hipode_welch_t_test", c_int, c_double_p, ctypes.c_size_t, c_double_p, ctypes.c_size_t, f64, c_double_p)
fill_pattern = _fn("hipode_fill_pattern", c_int, u64, u64, u32, u32, u32, c_float_p, c_float_p, c_float_p, c_float_p,
                   c_uint8_p, c_uint8_p)

if version() != 1:  # pragma: no cover
    raise ImportError(f"hipode: {_path} speaks C ABI version {version()}, this package version 1")
