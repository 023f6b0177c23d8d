// codec.cpp - the streaming encoder and the random-access decoder of stm.h, wrapped
// as the private classes _core.Encoder and _core.Decoder.
//
// Every C call runs with the GIL released.  A C object may be used by one thread at
// a time (stm.h), so each wrapper holds a mutex, always taken after the GIL is
// released (never the other way round: no lock-order deadlock).  Arrays handed out
// are allocated first and decoded into directly.
//
// Re-entrancy (issue 19 row 9): the encoder's output callback runs Python code
// (file.write) on the thread that holds the encoder's mutex, inside a C call.  That
// code may call the encoder again.  The queries (bytes_written, frames_pushed) never
// take the mutex: they read counters published under it, and from inside write()
// the counts as of that write.  Every call that would enter the C encoder again is
// refused with BadStateError instead of locking the mutex a second time (which
// would never return), and the call that is running then fails too (its write
// callback reports a failure), so the C encoder is never entered twice nor freed
// while it runs.
#include "common.hpp"

#include <atomic>
#include <thread>
#include <utility>
#include <vector>

namespace pystm {

namespace {

// Status plus the detail message read while the object was still locked.
struct call_result {
    stm_status status = STM_OK;
    std::string detail;
};

constexpr const char *kInsideWrite =
    "called from inside the output's write(): only the queries (bytes_written, "
    "frames_pushed, num_vertices) may be used there; the encode that called write() "
    "fails";

// Marks the thread that runs a C call of an object (holding its mutex) for the
// duration of the call.
class owner_scope {
public:
    explicit owner_scope(std::atomic<std::thread::id> &owner) : owner_(owner)
    {
        owner_.store(std::this_thread::get_id());
    }
    ~owner_scope() { owner_.store(std::thread::id()); }
    owner_scope(const owner_scope &) = delete;
    owner_scope &operator=(const owner_scope &) = delete;

private:
    std::atomic<std::thread::id> &owner_;
};

// The pystm.OutOfMemoryError of a result that could not be allocated: its element type,
// shape and size.
[[noreturn]] void raise_no_memory(const char *what, const char *type,
                                  const std::vector<py::ssize_t> &shape, double bytes)
{
    std::string dims;
    for (py::ssize_t n : shape)
        dims += (dims.empty() ? "" : ", ") + std::to_string(n);
    char size[64];
    snprintf(size, sizeof size, "%.3g GiB", bytes / (1024.0 * 1024.0 * 1024.0));
    raise_status(STM_ERROR_OUT_OF_MEMORY, what,
                 std::string("cannot allocate the ") + type + " [" + dims + "] result (" + size +
                     ")");
}

// A new array of `shape` (float32 or float64 frames); a failed allocation becomes
// pystm.OutOfMemoryError (a MemoryError) naming the shape and its size.
template <class T>
py::array_t<T, py::array::c_style> new_array(const char *what, std::vector<py::ssize_t> shape)
{
    double bytes = sizeof(T);
    for (py::ssize_t n : shape)
        bytes *= static_cast<double>(n);
    try {
        return py::array_t<T, py::array::c_style>(shape);
    } catch (py::error_already_set &e) {
        if (!e.matches(PyExc_MemoryError) && !e.matches(PyExc_ValueError))
            throw;
    } catch (const std::bad_alloc &) {
    }
    raise_no_memory(what, sizeof(T) == 8 ? "float64" : "float32", shape, bytes);
}

// stm_decoder_read_frames / _f64 by element type.
inline stm_status read_frames_t(stm_decoder *d, uint64_t first, uint64_t count, float *p)
{
    return stm_decoder_read_frames(d, first, count, p);
}
inline stm_status read_frames_t(stm_decoder *d, uint64_t first, uint64_t count, double *p)
{
    return stm_decoder_read_frames_f64(d, first, count, p);
}

// The numpy dtype of an stm_dtype (native byte order); a null dtype for an unknown one.
py::dtype numpy_dtype(stm_dtype d)
{
    switch (d) {
    case STM_DTYPE_INT8: return py::dtype::of<int8_t>();
    case STM_DTYPE_UINT8: return py::dtype::of<uint8_t>();
    case STM_DTYPE_INT16: return py::dtype::of<int16_t>();
    case STM_DTYPE_UINT16: return py::dtype::of<uint16_t>();
    case STM_DTYPE_INT32: return py::dtype::of<int32_t>();
    case STM_DTYPE_UINT32: return py::dtype::of<uint32_t>();
    case STM_DTYPE_INT64: return py::dtype::of<int64_t>();
    case STM_DTYPE_UINT64: return py::dtype::of<uint64_t>();
    case STM_DTYPE_FLOAT32: return py::dtype::of<float>();
    case STM_DTYPE_FLOAT64: return py::dtype::of<double>();
    }
    return py::dtype();
}

// A new C-ordered array of an stm_dtype; a failed allocation becomes
// pystm.OutOfMemoryError naming the shape, its dtype and its size.
py::array new_typed_array(const char *what, stm_dtype d, std::vector<py::ssize_t> shape)
{
    py::dtype dt = numpy_dtype(d);
    if (!dt)
        raise_status(STM_ERROR_CORRUPT, what, "the array has an unknown dtype");
    double bytes = static_cast<double>(stm_dtype_size(d));
    for (py::ssize_t n : shape)
        bytes *= static_cast<double>(n);
    try {
        return py::array(dt, shape);
    } catch (py::error_already_set &e) {
        if (!e.matches(PyExc_MemoryError) && !e.matches(PyExc_ValueError))
            throw;
    } catch (const std::bad_alloc &) {
    }
    const char *name = stm_dtype_name(d);
    raise_no_memory(what, name ? name : "array", shape, bytes);
}

// An stm_array_stats as the tuple (bytes, num_values, bound, max_error, rms_error,
// exact_values, missed) that pystm.ArrayStats is built from.
const char *dtype_name(stm_dtype d)
{
    const char *n = stm_dtype_name(d);
    return n ? n : "an unknown dtype";
}

py::tuple array_stats_tuple(const stm_array_stats &s)
{
    return py::make_tuple(s.bytes, s.num_values, s.bound, s.max_error, s.rms_error,
                          s.exact_values, s.missed);
}

class Encoder {
public:
    Encoder()
    {
        stm_status st = stm_encoder_create(&enc_, nullptr);
        if (st != STM_OK)
            raise_status(st, "stm_encoder_create", "");
    }
    ~Encoder()
    {
        // Free without finish: an unfinished PATH.partial is removed by libstm.
        stm_encoder_free(enc_);
    }
    Encoder(const Encoder &) = delete;
    Encoder &operator=(const Encoder &) = delete;

    void set_param(int id, double value)
    {
        check(run("set_param",
                  [&] { return stm_encoder_set_param(enc_, static_cast<stm_param>(id), value); }),
              "set_param");
    }

    double get_param(int id)
    {
        double v = 0;
        if (inside_write()) {
            // A read-only query: the C encoder is paused in this thread's callback.
            stm_status st = stm_encoder_get_param(enc_, static_cast<stm_param>(id), &v);
            if (st != STM_OK)
                raise_status(st, "get_param", stm_encoder_error_detail(enc_));
            return v;
        }
        check(run("get_param",
                  [&] { return stm_encoder_get_param(enc_, static_cast<stm_param>(id), &v); }),
              "get_param");
        return v;
    }

    void set_triangles(uint32_t num_vertices, const u32_array &triangles)
    {
        if (triangles.size() % 3 != 0)
            throw py::value_error("triangles must hold 3 point ids per triangle");
        size_t T = static_cast<size_t>(triangles.size() / 3);
        check(run("set_triangles",
                  [&] {
                      return stm_encoder_set_triangles(enc_, num_vertices, T, triangles.data());
                  }),
              "set_triangles");
        num_vertices_ = num_vertices;
        num_cells_ = T;
    }

    void set_mesh(uint32_t num_vertices, const std::optional<u8_array> &types,
                  const u32_array &offsets, const u32_array &connectivity)
    {
        size_t num_cells = check_cell_arrays(types, offsets, connectivity);
        const uint8_t *tp = types ? types->data() : nullptr;
        check(run("set_mesh",
                  [&] {
                      return stm_encoder_set_mesh(enc_, num_vertices, num_cells,
                                                  num_cells ? tp : nullptr,
                                                  num_cells ? offsets.data() : nullptr,
                                                  num_cells ? connectivity.data() : nullptr);
                  }),
              "set_mesh");
        num_vertices_ = num_vertices;
        num_cells_ = num_cells;
    }

    void open_file(const std::string &path)
    {
        check(run("open_file", [&] { return stm_encoder_open_file(enc_, path.c_str()); }),
              "open_file");
    }

    // Collect the stream in memory (for pystm.encode -> bytes); no GIL needed to write.
    void open_memory()
    {
        check(run("open_callback",
                  [&] { return stm_encoder_open_callback(enc_, &Encoder::memory_write, this); }),
              "open_callback");
    }

    // Write through file.write(bytes): the callback reacquires the GIL.
    void open_writer(py::object file)
    {
        refuse_inside_write("open_callback");
        writer_ = file.attr("write");
        check(run("open_callback",
                  [&] {
                      python_output_ = true; // read by publish(), under the mutex
                      return stm_encoder_open_callback(enc_, &Encoder::python_write, this);
                  }),
              "open_callback");
    }

    // Float32 frames go through stm_encoder_push_frames, float64 frames through
    // stm_encoder_push_frames_f64 (coded relative to the encoder's origin).
    template <class T>
    void push(const py::array_t<T, py::array::c_style> &xyz, const std::optional<f64_array> &times)
    {
        refuse_inside_write("push_frames");
        if (num_vertices_ == 0)
            throw py::value_error("the mesh is not set");
        const size_t per_frame = 3 * static_cast<size_t>(num_vertices_);
        if (static_cast<size_t>(xyz.size()) % per_frame != 0)
            throw py::value_error("frames must hold 3 * num_vertices floats each");
        size_t n = static_cast<size_t>(xyz.size()) / per_frame;
        if (times && static_cast<size_t>(times->size()) != n)
            throw py::value_error("times must hold one entry per frame");
        const double *tp = times ? times->data() : nullptr;
        check(run("push_frames",
                  [&] {
                      if constexpr (sizeof(T) == 8)
                          return stm_encoder_push_frames_f64(enc_, xyz.data(), n, tp);
                      else
                          return stm_encoder_push_frames(enc_, xyz.data(), n, tp);
                  }),
              "push_frames");
    }

    // stm_encoder_add_array; returns the array's index.  The declaration is kept, so
    // that push_array can check the buffer it hands to C (which reads num_frames x
    // tuples x components elements from it).
    uint32_t add_array(const std::string &name, int association, int dtype,
                       uint32_t components, uint32_t flags)
    {
        if (name.find('\0') != std::string::npos)
            raise_status(STM_ERROR_INVALID_ARGUMENT, "add_array",
                         "array name '" + name.substr(0, name.find('\0')) +
                             "...' holds a zero byte");
        uint32_t index = 0;
        check(run("add_array",
                  [&] {
                      return stm_encoder_add_array(
                          enc_, name.c_str(), static_cast<stm_association>(association),
                          static_cast<stm_dtype>(dtype), components, flags, &index);
                  }),
              "add_array");
        if (index >= arrays_.size())
            arrays_.resize(static_cast<size_t>(index) + 1);
        arrays_[index] = {static_cast<stm_dtype>(dtype), components,
                          association == STM_CELL_DATA ? num_cells_ : num_vertices_, name};
        return index;
    }

    void set_array_bound(uint32_t index, double max_error, double max_error_rel,
                         double reference_range)
    {
        check(run("set_array_bound",
                  [&] {
                      return stm_encoder_set_array_bound(enc_, index, max_error, max_error_rel,
                                                         reference_range);
                  }),
              "set_array_bound");
    }

    void set_array_target_rms(uint32_t index, double rms_error, double rms_error_rel,
                              double reference_range)
    {
        check(run("set_array_target_rms",
                  [&] {
                      return stm_encoder_set_array_target_rms(enc_, index, rms_error,
                                                              rms_error_rel, reference_range);
                  }),
              "set_array_target_rms");
    }

    // stm_encoder_push_array: `values` must be C-ordered, in native byte order, of the
    // array's dtype and hold exactly num_frames x tuples x components elements.
    void push_array(uint32_t index, const py::array &values, size_t num_frames)
    {
        refuse_inside_write("push_array");
        if (index >= arrays_.size() || arrays_[index].components == 0)
            raise_status(STM_ERROR_INVALID_ARGUMENT, "push_array",
                         "no array of index " + std::to_string(index) + " is declared");
        const array_decl &a = arrays_[index];
        py::dtype want = numpy_dtype(a.dtype);
        if (!values.dtype().is(want) &&
            !(values.dtype().kind() == want.kind() &&
              values.dtype().itemsize() == want.itemsize() &&
              values.dtype().attr("isnative").cast<bool>()))
            throw py::type_error("array '" + a.name + "' holds " +
                                 std::string(py::str(values.dtype())) + " values, declared " +
                                 dtype_name(a.dtype));
        if (!(values.flags() & py::array::c_style))
            throw py::value_error("array '" + a.name + "': values must be C-contiguous");
        const double want_n = static_cast<double>(num_frames) * static_cast<double>(a.tuples) *
                              static_cast<double>(a.components);
        if (static_cast<double>(values.size()) != want_n)
            raise_status(STM_ERROR_INVALID_ARGUMENT, "push_array",
                         "array '" + a.name + "': " + std::to_string(values.size()) +
                             " values for " + std::to_string(num_frames) + " frame(s) of " +
                             std::to_string(a.tuples) + " x " + std::to_string(a.components));
        const void *p = values.data();
        check(run("push_array",
                  [&] { return stm_encoder_push_array(enc_, index, p, num_frames); }),
              "push_array");
    }

    py::tuple array_stats(uint32_t index)
    {
        stm_array_stats s{};
        if (inside_write()) {
            stm_status st = stm_encoder_array_stats(enc_, index, &s);
            if (st != STM_OK)
                raise_status(st, "array_stats", stm_encoder_error_detail(enc_));
            return array_stats_tuple(s);
        }
        check(run("array_stats", [&] { return stm_encoder_array_stats(enc_, index, &s); }),
              "array_stats");
        return array_stats_tuple(s);
    }

    // (status, detail): STM_OK, or STM_WARNING_TARGET_MISSED for a complete file that
    // misses a promise (the Python layer decides between an exception and a warning);
    // every other status raises.
    py::tuple finish()
    {
        call_result r = run("finish", [&] { return stm_encoder_finish(enc_); });
        if (r.status == STM_WARNING_TARGET_MISSED && !pending_) {
            return py::make_tuple(static_cast<int>(r.status), r.detail);
        }
        check(r, "finish");
        return py::make_tuple(static_cast<int>(r.status), r.detail);
    }

    // stm_encoder_stats (valid after finish too), as the tuple error_stats_tuple makes.
    py::tuple stats()
    {
        stm_error_stats s{};
        if (inside_write()) {
            stm_status st = stm_encoder_stats(enc_, &s);
            if (st != STM_OK)
                raise_status(st, "stats", "");
            return error_stats_tuple(s);
        }
        check(run("stats", [&] { return stm_encoder_stats(enc_, &s); }), "stats");
        return error_stats_tuple(s);
    }

    // stm_encoder_normal_error: (mean, p95, max) in degrees and (counted, degenerate,
    // faceless), as pystm._core.normal_error gives them.
    py::tuple normal_error()
    {
        stm_normal_error e{};
        check(run("normal_error", [&] { return stm_encoder_normal_error(enc_, &e); }),
              "normal_error");
        return py::make_tuple(e.mean_deg, e.p95_deg, e.max_deg, e.counted, e.degenerate,
                              e.faceless);
    }

    py::bytes take_bytes()
    {
        refuse_inside_write("take_bytes");
        std::string out;
        {
            py::gil_scoped_release nogil;
            std::lock_guard<std::mutex> lock(mu_);
            out.swap(memory_);
        }
        return py::bytes(out);
    }

    // Lock-free queries: the counts published after the last C call (inside the
    // output's write(), the counts as of that write; after close, the final ones).
    uint64_t bytes_written() const { return bytes_.load(); }
    uint64_t frames_pushed() const { return frames_.load(); }

    void close()
    {
        refuse_inside_write("close");
        {
            py::gil_scoped_release nogil;
            std::lock_guard<std::mutex> lock(mu_);
            if (enc_) {
                publish();
                stm_encoder_free(enc_);
                enc_ = nullptr;
            }
        }
        writer_ = py::object();
    }

private:
    bool inside_write() const { return owner_.load() == std::this_thread::get_id(); }

    // Refuse a call made from inside the output's write() (the only way this thread
    // can run Python while it holds the mutex), and make that encode fail.
    void refuse_inside_write(const char *what)
    {
        if (!inside_write())
            return;
        reentered_ = true;
        raise_status(STM_ERROR_BAD_STATE, what, kInsideWrite);
    }

    // Under the mutex, with enc_ open: publish the counts for the lock-free queries.
    // A Python output's byte count is what its write() accepted (python_write).
    void publish()
    {
        frames_.store(stm_encoder_frames_pushed(enc_));
        if (!python_output_)
            bytes_.store(stm_encoder_bytes_written(enc_));
    }

    template <class F> call_result run(const char *what, F &&f)
    {
        refuse_inside_write(what);
        call_result r;
        py::gil_scoped_release nogil;
        std::lock_guard<std::mutex> lock(mu_);
        if (!enc_) {
            r.status = STM_ERROR_BAD_STATE;
            r.detail = "the encoder is closed";
            return r;
        }
        {
            owner_scope owner(owner_);
            r.status = f();
        }
        publish();
        if (r.status != STM_OK)
            r.detail = stm_encoder_error_detail(enc_);
        return r;
    }

    void check(const call_result &r, const char *what)
    {
        if (pending_) {
            // The write callback raised: report the Python exception itself.
            py::error_already_set e = std::move(*pending_);
            pending_.reset();
            throw e;
        }
        if (r.status != STM_OK)
            raise_status(r.status, what, r.detail);
    }

    static int memory_write(void *opaque, const void *data, size_t size)
    {
        auto *self = static_cast<Encoder *>(opaque);
        try {
            self->memory_.append(static_cast<const char *>(data), size);
        } catch (...) {
            return 1;
        }
        return 0;
    }

    // Raise (into pending_) the error of a write() that called a refused method but
    // returned normally (it caught the BadStateError).
    [[noreturn]] static void raise_reentered()
    {
        raise_status(STM_ERROR_BAD_STATE, "write",
                     "push, finish or close was called from inside the output's write() "
                     "and refused (BadStateError); write() went on, but the encode that "
                     "called it fails");
    }

    static int python_write(void *opaque, const void *data, size_t size)
    {
        auto *self = static_cast<Encoder *>(opaque);
        py::gil_scoped_acquire gil;
        try {
            // A Ctrl-C that arrived while C worked: write() may be a C function that
            // never looks at signals.
            if (PyErr_CheckSignals() != 0)
                throw py::error_already_set();
            // This thread is inside the C call: the counts can be read directly.
            self->frames_.store(stm_encoder_frames_pushed(self->enc_));
            const char *p = static_cast<const char *>(data);
            while (size > 0) {
                py::object n = self->writer_(py::bytes(p, size));
                // Raw files may write less than asked and return the count.
                size_t done = size;
                if (!n.is_none()) {
                    long long k = n.cast<long long>();
                    if (k <= 0)
                        throw py::value_error("file.write wrote nothing");
                    done = static_cast<size_t>(k) < size ? static_cast<size_t>(k) : size;
                }
                p += done;
                size -= done;
                self->bytes_.store(self->bytes_.load() + done);
                if (self->reentered_)
                    raise_reentered();
            }
            if (PyErr_CheckSignals() != 0)
                throw py::error_already_set();
        } catch (py::error_already_set &e) {
            self->pending_ = std::move(e);
            return 1;
        } catch (const std::exception &e) {
            PyErr_SetString(PyExc_OSError, e.what());
            self->pending_ = py::error_already_set();
            return 1;
        }
        return 0;
    }

    stm_encoder *enc_ = nullptr;
    std::mutex mu_;
    // The thread running a C call of enc_ (holding mu_), if any.
    std::atomic<std::thread::id> owner_{};
    std::atomic<uint64_t> frames_{0};
    std::atomic<uint64_t> bytes_{0};
    bool python_output_ = false;
    bool reentered_ = false; // a refused call was made from inside write()
    uint32_t num_vertices_ = 0;
    size_t num_cells_ = 0;
    struct array_decl {
        stm_dtype dtype = STM_DTYPE_FLOAT32;
        uint32_t components = 0;
        size_t tuples = 0;
        std::string name;
    };
    std::vector<array_decl> arrays_; // by index, as declared
    std::string memory_;
    py::object writer_;
    std::optional<py::error_already_set> pending_;
};

class Decoder {
public:
    Decoder()
    {
        stm_status st = stm_decoder_create(&dec_, nullptr);
        if (st != STM_OK)
            raise_status(st, "stm_decoder_create", "");
    }
    ~Decoder() { stm_decoder_free(dec_); }
    Decoder(const Decoder &) = delete;
    Decoder &operator=(const Decoder &) = delete;

    void open_file(const std::string &path)
    {
        check(run([&] {
                  checked_.clear();
                  return stm_decoder_open_file(dec_, path.c_str());
              }),
              "open_file");
        data_ = py::object();
    }

    // open_memory borrows: keep the (immutable) bytes object alive with the decoder.
    void open_memory(py::bytes data)
    {
        char *p = nullptr;
        Py_ssize_t n = 0;
        if (PyBytes_AsStringAndSize(data.ptr(), &p, &n) != 0)
            throw py::error_already_set();
        check(run([&] {
                  checked_.clear();
                  return stm_decoder_open_memory(dec_, p, static_cast<size_t>(n));
              }),
              "open_memory");
        data_ = data;
    }

    void close()
    {
        {
            py::gil_scoped_release nogil;
            std::lock_guard<std::mutex> lock(mu_);
            stm_decoder_free(dec_);
            dec_ = nullptr;
            closed_.store(true);
        }
        data_ = py::object();
    }

    bool closed() const { return closed_.load(); }

    // stm_decoder_set_threads: kept by the decoder across opens.
    void set_threads(uint32_t threads)
    {
        stm_status st;
        {
            py::gil_scoped_release nogil;
            std::lock_guard<std::mutex> lock(mu_);
            st = dec_ ? stm_decoder_set_threads(dec_, threads) : STM_ERROR_BAD_STATE;
        }
        if (st != STM_OK)
            raise_status(st, "set_threads", dec_ ? stm_decoder_error_detail(dec_) : "");
    }

    // A query of the open stream; BadStateError once the reader is closed (issue 19
    // row 12: no count of 0 or stale answer from a closed reader).
    template <class T, class F> T query(const char *what, F &&f)
    {
        T v{};
        bool open = false;
        {
            py::gil_scoped_release nogil;
            std::lock_guard<std::mutex> lock(mu_);
            if (dec_) {
                open = true;
                v = f(dec_);
            }
        }
        if (!open)
            raise_status(STM_ERROR_BAD_STATE, what, "the reader is closed");
        return v;
    }

    py::tuple get_cells()
    {
        size_t nc = query<size_t>("get_cells", [](stm_decoder *d) { return stm_decoder_num_cells(d); });
        size_t ns = query<size_t>("get_cells",
                                  [](stm_decoder *d) { return stm_decoder_connectivity_size(d); });
        u8_array types(static_cast<py::ssize_t>(nc));
        u32_array offsets(static_cast<py::ssize_t>(nc + 1));
        u32_array conn(static_cast<py::ssize_t>(ns));
        uint8_t *tp = types.mutable_data();
        uint32_t *op = offsets.mutable_data();
        uint32_t *cp = conn.mutable_data();
        check(run([&] { return stm_decoder_get_cells(dec_, tp, op, cp); }), "get_cells");
        return py::make_tuple(types, offsets, conn);
    }

    f64_array get_times()
    {
        // F is bounded by the index (which holds one f64 time per frame).
        uint64_t n = query<uint64_t>("get_times",
                                     [](stm_decoder *d) { return stm_decoder_num_frames(d); });
        f64_array times(static_cast<py::ssize_t>(n));
        double *tp = times.mutable_data();
        check(run([&] { return stm_decoder_get_times(dec_, tp); }), "get_times");
        return times;
    }

    // The recorded parameter, or None when the stream does not record it.
    py::object get_param(int id)
    {
        double v = 0;
        call_result r =
            run([&] { return stm_decoder_get_param(dec_, static_cast<stm_param>(id), &v); });
        if (r.status == STM_ERROR_INVALID_ARGUMENT)
            return py::none();
        check(r, "get_param");
        return py::float_(v);
    }

    py::tuple segment_info(uint32_t s)
    {
        uint64_t first = 0, bytes = 0;
        uint32_t n = 0, scase = 0, codec = 0, groups = 0;
        check(run([&] {
                  return stm_decoder_segment_info(dec_, s, &first, &n, &bytes, &scase, &codec,
                                                  &groups);
              }),
              "segment_info");
        return py::make_tuple(first, n, bytes, scase, codec, groups);
    }

    py::tuple segment_group(uint32_t s, uint32_t g)
    {
        uint32_t nv = 0, nc = 0;
        check(run([&] { return stm_decoder_segment_group(dec_, s, g, &nv, &nc); }),
              "segment_group");
        return py::make_tuple(nv, nc);
    }

    u32_array segment_labels(uint32_t s)
    {
        // The header's vertex count sizes the array: check the segment first.
        check(run([&] { return check_segment(s); }), "segment_labels");
        u32_array labels(static_cast<py::ssize_t>(num_vertices()));
        uint32_t *lp = labels.mutable_data();
        check(run([&] { return stm_decoder_segment_labels(dec_, s, lp); }), "segment_labels");
        return labels;
    }

    template <class T> py::array_t<T, py::array::c_style> read_frame(uint64_t t)
    {
        const uint32_t V = checked_vertices("read_frame", &t, 1, false);
        auto out = new_array<T>("read_frame", {static_cast<py::ssize_t>(V), 3});
        T *p = out.mutable_data();
        check(run([&] { return read_frames_t(dec_, t, 1, p); }), "read_frame");
        return out;
    }

    template <class T>
    py::array_t<T, py::array::c_style> read_frames(uint64_t first, uint64_t count)
    {
        const uint64_t range[2] = {first, count};
        const uint32_t V = checked_vertices("read_frames", range, 2, true);
        auto out = new_array<T>(
            "read_frames", {static_cast<py::ssize_t>(count), static_cast<py::ssize_t>(V), 3});
        T *p = out.mutable_data();
        if (count == 0)
            return out;
        check(run([&] { return read_frames_t(dec_, first, count, p); }), "read_frames");
        return out;
    }

    // Frames at arbitrary indices (slices with a step, fancy indexing): each decoded
    // straight into its place; runs of consecutive indices go through read_frames.
    template <class T> py::array_t<T, py::array::c_style> read_indices(const u64_array &indices)
    {
        const size_t n = static_cast<size_t>(indices.size());
        const uint64_t *idx = indices.data();
        const uint32_t V = checked_vertices("read_frames", idx, n, false);
        const size_t per_frame = 3 * static_cast<size_t>(V);
        auto out = new_array<T>(
            "read_frames", {static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(V), 3});
        T *p = out.mutable_data();
        check(run([&] {
                  size_t i = 0;
                  while (i < n) {
                      size_t j = i + 1;
                      while (j < n && idx[j] == idx[j - 1] + 1)
                          j++;
                      stm_status st = read_frames_t(dec_, idx[i], j - i, p + i * per_frame);
                      if (st != STM_OK)
                          return st;
                      i = j;
                  }
                  return STM_OK;
              }),
              "read_frames");
        return out;
    }

    // 64 if the file records float64 input, else 32 (stm_decoder_input_precision).
    unsigned input_precision()
    {
        unsigned bits = 0;
        check(run([&] {
                  bits = stm_decoder_input_precision(dec_);
                  return bits ? STM_OK : STM_ERROR_CORRUPT;
              }),
              "input_precision");
        return bits;
    }

    py::tuple segment_stats(uint32_t s)
    {
        stm_error_stats st{};
        check(run([&] { return stm_decoder_segment_stats(dec_, s, &st); }), "segment_stats");
        return error_stats_tuple(st);
    }

    py::tuple stats()
    {
        stm_error_stats st{};
        check(run([&] { return stm_decoder_stats(dec_, &st); }), "stats");
        return error_stats_tuple(st);
    }

    // ---- arrays (format 1.3) ----------------------------------------------------

    uint32_t num_arrays()
    {
        return query<uint32_t>("num_arrays",
                               [](stm_decoder *d) { return stm_decoder_num_arrays(d); });
    }

    // (name, association, dtype, components, flags, max_error, max_error_rel,
    //  reference_range, num_tuples)
    py::tuple array_info(uint32_t index)
    {
        stm_array_info info{};
        std::string name;
        check(run([&] {
                  stm_status st = stm_decoder_array_info(dec_, index, &info);
                  if (st == STM_OK)
                      name = info.name ? info.name : ""; // copied while the stream is locked
                  return st;
              }),
              "array_info");
        return py::make_tuple(py::bytes(name), static_cast<int>(info.association),
                              static_cast<int>(info.dtype), info.components, info.flags,
                              info.max_error, info.max_error_rel, info.reference_range,
                              info.num_tuples);
    }

    // The index of the array of that name and association, or None.
    py::object find_array(const std::string &name, int association)
    {
        uint32_t index = 0;
        call_result r = run([&] {
            return stm_decoder_find_array(dec_, name.c_str(),
                                          static_cast<stm_association>(association), &index);
        });
        if (r.status == STM_ERROR_INVALID_ARGUMENT)
            return py::none();
        check(r, "find_array");
        return py::int_(index);
    }

    // Frames [first, first + count) of array `index` as [count, tuples, components] in
    // the array's dtype.  As for frames, the segments the read covers are checked
    // before the result (sized from the declaration's tuple count) is allocated.
    py::array read_array(uint32_t index, uint64_t first, uint64_t count)
    {
        const uint64_t range[2] = {first, count};
        stm_array_info info = checked_array("read_array", index, range, 2, true);
        py::array out = new_typed_array(
            "read_array", info.dtype,
            {static_cast<py::ssize_t>(count), static_cast<py::ssize_t>(info.num_tuples),
             static_cast<py::ssize_t>(info.components)});
        if (count == 0)
            return out;
        void *p = out.mutable_data();
        check(run([&] { return stm_decoder_read_array(dec_, index, first, count, p); }),
              "read_array");
        return out;
    }

    // The frames of `indices` (runs of consecutive ones read together).
    py::array read_array_indices(uint32_t index, const u64_array &indices)
    {
        const size_t n = static_cast<size_t>(indices.size());
        const uint64_t *idx = indices.data();
        stm_array_info info = checked_array("read_array", index, idx, n, false);
        py::array out = new_typed_array(
            "read_array", info.dtype,
            {static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(info.num_tuples),
             static_cast<py::ssize_t>(info.components)});
        const size_t per_frame = static_cast<size_t>(info.num_tuples) * info.components *
                                 stm_dtype_size(info.dtype);
        char *p = static_cast<char *>(out.mutable_data());
        check(run([&] {
                  size_t i = 0;
                  while (i < n) {
                      size_t j = i + 1;
                      while (j < n && idx[j] == idx[j - 1] + 1)
                          j++;
                      stm_status st =
                          stm_decoder_read_array(dec_, index, idx[i], j - i, p + i * per_frame);
                      if (st != STM_OK)
                          return st;
                      i = j;
                  }
                  return STM_OK;
              }),
              "read_array");
        return out;
    }

    py::tuple array_stats(uint32_t index)
    {
        stm_array_stats st{};
        check(run([&] { return stm_decoder_array_stats(dec_, index, &st); }), "array_stats");
        return array_stats_tuple(st);
    }

    uint32_t num_vertices()
    {
        return query<uint32_t>("num_vertices",
                               [](stm_decoder *d) { return stm_decoder_num_vertices(d); });
    }

private:
    // The declaration of array `index`, once the segments of the frames to be read are
    // checked (as checked_vertices does for the positions).
    stm_array_info checked_array(const char *what, uint32_t index, const uint64_t *frames,
                                 size_t n, bool is_range)
    {
        stm_array_info info{};
        check(run([&] {
                  stm_status st = stm_decoder_array_info(dec_, index, &info);
                  if (st != STM_OK)
                      return st;
                  if (is_range)
                      st = check_frames(frames[0], frames[1]);
                  else
                      for (size_t i = 0; i < n && st == STM_OK; i++)
                          st = check_frames(frames[i], 1);
                  return st;
              }),
              what);
        if (stm_dtype_size(info.dtype) == 0 || info.components == 0)
            raise_status(STM_ERROR_CORRUPT, what, "the array's declaration is invalid");
        return info;
    }

    // The vertex count, once the segments of the frames to be read are checked (see
    // check_segment): `frames` holds n frame indices, or, with `is_range`, the pair
    // (first, count).
    uint32_t checked_vertices(const char *what, const uint64_t *frames, size_t n, bool is_range)
    {
        uint32_t V = 0;
        check(run([&] {
                  stm_status st = STM_OK;
                  if (is_range)
                      st = check_frames(frames[0], frames[1]);
                  else
                      for (size_t i = 0; i < n && st == STM_OK; i++)
                          st = check_frames(frames[i], 1);
                  V = stm_decoder_num_vertices(dec_);
                  return st;
              }),
              what);
        return V;
    }

    // Under the mutex, with a stream open.  Header trust (issue 19 row 11): the arrays
    // handed out are sized from the header's vertex count, so before one is allocated
    // every segment it covers is read and checked once (stm_decoder_segment_info: CRC,
    // its header and group table against the stream's vertex count), which reads a
    // chunk but decodes nothing.  A header whose counts the segments contradict is
    // then CorruptDataError before anything of its size is allocated.
    stm_status check_segment(uint32_t s)
    {
        if (s < checked_.size() && checked_[s])
            return STM_OK;
        stm_status st =
            stm_decoder_segment_info(dec_, s, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr);
        if (st != STM_OK)
            return st;
        if (s >= checked_.size())
            checked_.resize(static_cast<size_t>(s) + 1, 0);
        checked_[s] = 1;
        return STM_OK;
    }

    // Check the segments of frames [first, first + count).
    stm_status check_frames(uint64_t first, uint64_t count)
    {
        uint64_t f = first;
        const uint64_t end = first + count;
        while (f < end) {
            uint32_t s = 0, n = 0;
            uint64_t sf = 0;
            stm_status st = stm_decoder_segment_of_frame(dec_, f, &s, &sf, &n);
            if (st != STM_OK)
                return st;
            st = check_segment(s);
            if (st != STM_OK)
                return st;
            f = sf + n > f ? sf + n : f + 1;
        }
        return STM_OK;
    }

    template <class F> call_result run(F &&f)
    {
        call_result r;
        py::gil_scoped_release nogil;
        std::lock_guard<std::mutex> lock(mu_);
        if (!dec_) {
            r.status = STM_ERROR_BAD_STATE;
            r.detail = "the reader is closed";
            return r;
        }
        r.status = f();
        if (r.status != STM_OK)
            r.detail = stm_decoder_error_detail(dec_);
        return r;
    }

    void check(const call_result &r, const char *what)
    {
        if (r.status != STM_OK)
            raise_status(r.status, what, r.detail);
    }

    stm_decoder *dec_ = nullptr;
    std::mutex mu_;
    std::atomic<bool> closed_{false};
    std::vector<uint8_t> checked_; // segments already checked by check_segment
    py::object data_;
};

} // namespace

void bind_codec(py::module_ &m)
{
    py::class_<Encoder>(m, "Encoder", "Private wrapper of stm_encoder; use pystm.Encoder.")
        .def(py::init<>())
        .def("set_param", &Encoder::set_param, py::arg("id"), py::arg("value"))
        .def("get_param", &Encoder::get_param, py::arg("id"))
        .def("set_triangles", &Encoder::set_triangles, py::arg("num_vertices"),
             py::arg("triangles"))
        .def("set_mesh", &Encoder::set_mesh, py::arg("num_vertices"), py::arg("types"),
             py::arg("offsets"), py::arg("connectivity"))
        .def("open_file", &Encoder::open_file, py::arg("path"))
        .def("open_memory", &Encoder::open_memory)
        .def("open_writer", &Encoder::open_writer, py::arg("file"))
        .def("push", &Encoder::push<float>, py::arg("xyz"), py::arg("times"))
        .def("push_f64", &Encoder::push<double>, py::arg("xyz"), py::arg("times"))
        .def("finish", &Encoder::finish)
        .def("stats", &Encoder::stats)
        .def("normal_error", &Encoder::normal_error)
        .def("take_bytes", &Encoder::take_bytes)
        .def("bytes_written", &Encoder::bytes_written)
        .def("frames_pushed", &Encoder::frames_pushed)
        .def("add_array", &Encoder::add_array, py::arg("name"), py::arg("association"),
             py::arg("dtype"), py::arg("components"), py::arg("flags"))
        .def("set_array_bound", &Encoder::set_array_bound, py::arg("index"),
             py::arg("max_error"), py::arg("max_error_rel"), py::arg("reference_range"))
        .def("set_array_target_rms", &Encoder::set_array_target_rms, py::arg("index"),
             py::arg("rms_error"), py::arg("rms_error_rel"), py::arg("reference_range"))
        .def("push_array", &Encoder::push_array, py::arg("index"), py::arg("values"),
             py::arg("num_frames"))
        .def("array_stats", &Encoder::array_stats, py::arg("index"))
        .def("close", &Encoder::close);

    py::class_<Decoder>(m, "Decoder", "Private wrapper of stm_decoder; use pystm.open.")
        .def(py::init<>())
        .def("open_file", &Decoder::open_file, py::arg("path"))
        .def("open_memory", &Decoder::open_memory, py::arg("data"))
        .def("close", &Decoder::close)
        .def("set_threads", &Decoder::set_threads, py::arg("threads"))
        .def_property_readonly("closed", &Decoder::closed)
        .def("num_vertices", &Decoder::num_vertices)
        .def("num_frames",
             [](Decoder &d) {
                 return d.query<uint64_t>("num_frames",
                                         [](stm_decoder *p) { return stm_decoder_num_frames(p); });
             })
        .def("num_cells",
             [](Decoder &d) {
                 return d.query<size_t>("num_cells",
                                       [](stm_decoder *p) { return stm_decoder_num_cells(p); });
             })
        .def("num_segments",
             [](Decoder &d) {
                 return d.query<uint32_t>(
                     "num_segments", [](stm_decoder *p) { return stm_decoder_num_segments(p); });
             })
        .def("is_truncated",
             [](Decoder &d) {
                 return d.query<int>("is_truncated",
                                    [](stm_decoder *p) { return stm_decoder_is_truncated(p); }) !=
                        0;
             })
        .def("format_version",
             [](Decoder &d) {
                 return d.query<unsigned>(
                     "format_version", [](stm_decoder *p) { return stm_decoder_format_version(p); });
             })
        .def("connectivity_bytes",
             [](Decoder &d) {
                 return d.query<uint64_t>("connectivity_bytes", [](stm_decoder *p) {
                     return stm_decoder_connectivity_bytes(p);
                 });
             })
        .def("connectivity_encoding",
             [](Decoder &d) {
                 return d.query<uint32_t>("connectivity_encoding", [](stm_decoder *p) {
                     return stm_decoder_connectivity_encoding(p);
                 });
             })
        .def("get_cells", &Decoder::get_cells)
        .def("get_times", &Decoder::get_times)
        .def("get_param", &Decoder::get_param, py::arg("id"))
        .def("segment_info", &Decoder::segment_info, py::arg("segment"))
        .def("segment_group", &Decoder::segment_group, py::arg("segment"), py::arg("group"))
        .def("segment_labels", &Decoder::segment_labels, py::arg("segment"))
        .def("read_frame", &Decoder::read_frame<float>, py::arg("t"))
        .def("read_frames", &Decoder::read_frames<float>, py::arg("first"), py::arg("count"))
        .def("read_indices", &Decoder::read_indices<float>, py::arg("indices"))
        .def("read_frame_f64", &Decoder::read_frame<double>, py::arg("t"))
        .def("read_frames_f64", &Decoder::read_frames<double>, py::arg("first"),
             py::arg("count"))
        .def("read_indices_f64", &Decoder::read_indices<double>, py::arg("indices"))
        .def("input_precision", &Decoder::input_precision)
        .def("segment_stats", &Decoder::segment_stats, py::arg("segment"))
        .def("stats", &Decoder::stats)
        .def("num_arrays", &Decoder::num_arrays)
        .def("array_info", &Decoder::array_info, py::arg("index"))
        .def("find_array", &Decoder::find_array, py::arg("name"), py::arg("association"))
        .def("read_array", &Decoder::read_array, py::arg("index"), py::arg("first"),
             py::arg("count"))
        .def("read_array_indices", &Decoder::read_array_indices, py::arg("index"),
             py::arg("indices"))
        .def("array_stats", &Decoder::array_stats, py::arg("index"));
}

} // namespace pystm
