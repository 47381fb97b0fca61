// DragonPath C++17 wrapper: header-only RAII over dragonpath.h.
//
// Error model: exceptions. Every failing call throws dragonpath::Error, which carries the
// DpStatus and the library's message for it. Handles are move-only and free themselves.
// Thread-safety is the C API's: Scene and Result are immutable; Planner calls are thread-safe.
// Units metres, frame right-handed +Y up (see dragonpath.h).
//
// Bake, predictor and live-world calls are declared by dragonpath.h only under
// DRAGONPATH_BAKE, DRAGONPATH_ONNX and DRAGONPATH_LIVE, which the build defines when the
// library has them (the CMake package reads that from the library); this header never
// defines them, so it cannot promise calls the linked library lacks.
#pragma once

#include "dragonpath.h"

#include <cstdint>
#include <exception>
#include <functional>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace dragonpath {

/// A failed call: its status and the library's message.
class Error : public std::runtime_error {
public:
    Error(DpStatus status, const std::string& message) : std::runtime_error(message), status_(status) {}
    DpStatus status() const noexcept { return status_; }

private:
    DpStatus status_;
};

/// The calling thread's last error message.
inline std::string last_error() {
    size_t n = 0;
    dp_last_error_message(nullptr, 0, &n);
    std::string s(n + 1, '\0');
    if (dp_last_error_message(&s[0], s.size(), &n) != DP_STATUS_OK) return {};
    s.resize(n);
    return s;
}

/// Throws Error unless `s` is DP_STATUS_OK.
inline void check(DpStatus s) {
    if (s != DP_STATUS_OK) throw Error(s, last_error());
}

/// Throws unless the loaded library speaks the header's ABI.
inline void check_abi() {
    if (dp_abi_version() != DP_ABI_VERSION)
        throw Error(DP_STATUS_ERR_INTERNAL, "libdragonpath ABI " + std::to_string(dp_abi_version()) +
                                                " does not match dragonpath.h ABI " + std::to_string(DP_ABI_VERSION));
}

/// Whether the linked library has the learned predictor (dp_has_predictor); scenes and their
/// semantic prior work either way.
inline bool has_predictor() noexcept { return dp_has_predictor() == 1; }

/// Sets (or clears, with nullptr) the library's log callback (dp_set_log_callback). It may be
/// called on any thread, planner workers included, so it must be thread-safe and must not
/// throw (an exception cannot cross the C callback: catch everything inside it); `userdata` is
/// passed back unchanged and must stay valid until the callback is replaced, which waits for
/// calls in flight. Inside the callback, set_log_callback throws (DP_STATUS_ERR_INVALID_ARGUMENT)
/// and what failing DragonPath calls would log is dropped.
inline void set_log_callback(DpLogCallback callback, void* userdata = nullptr) {
    check(dp_set_log_callback(callback, userdata));
}

namespace detail {
template <typename T, void (*Free)(T*)>
class Handle {
public:
    Handle() = default;
    explicit Handle(T* h) noexcept : h_(h) {}
    Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
    Handle& operator=(Handle&& o) noexcept {
        if (this != &o) {
            Free(h_);
            h_ = std::exchange(o.h_, nullptr);
        }
        return *this;
    }
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;
    ~Handle() { Free(h_); }
    T* get() const noexcept { return h_; }

private:
    T* h_ = nullptr;
};

/// A string the C API copies like dp_last_error_message: probe for the length, then copy.
template <typename F>
std::string fetch_string(F&& f) {
    size_t n = 0;
    DpStatus st = f(nullptr, 0, &n);
    if (st != DP_STATUS_ERR_BUFFER_TOO_SMALL) check(st);
    std::string s(n + 1, '\0');
    check(f(&s[0], s.size(), &n));
    s.resize(n);
    return s;
}

/// The names 0..count-1 from `name(index)`, in index order (the count asked once).
template <typename F>
std::vector<std::string> names(uint32_t count, F&& name) {
    std::vector<std::string> v;
    v.reserve(count);
    for (uint32_t i = 0; i < count; ++i) v.push_back(name(i));
    return v;
}

/// Throws DP_STATUS_ERR_INVALID_ARGUMENT with `what` unless `ok`: buffer sizes the C API
/// cannot see are checked here, before the call.
inline void require(bool ok, const std::string& what) {
    if (!ok) throw Error(DP_STATUS_ERR_INVALID_ARGUMENT, what);
}

template <typename T, typename F>
std::vector<T> fetch(F&& f) {
    size_t need = 0;
    DpStatus s = f(nullptr, 0, &need);
    if (s != DP_STATUS_ERR_BUFFER_TOO_SMALL && s != DP_STATUS_OK) check(s);
    if (need == 0) return {};  // an empty vector's data() may be NULL: that is a probe again
    std::vector<T> v(need);
    size_t got = 0;
    check(f(v.data(), v.size(), &got));
    v.resize(got);
    return v;
}
}  // namespace detail

/// A finished plan.
class Result {
public:
    explicit Result(DpResult* r) : h_(r) {}
    std::vector<DpVec3> control_points() const {
        return detail::fetch<DpVec3>([&](DpVec3* b, size_t c, size_t* n) { return dp_result_control_points(h_.get(), b, c, n); });
    }
    std::vector<DpWaypoint> waypoints() const {
        return detail::fetch<DpWaypoint>([&](DpWaypoint* b, size_t c, size_t* n) { return dp_result_waypoints(h_.get(), b, c, n); });
    }
    /** Story steps left out for want of a compatible place (DP_BELOW_FLOOR_DROP). */
    std::vector<uint32_t> dropped_steps() const {
        return detail::fetch<uint32_t>([&](uint32_t* b, size_t c, size_t* n) { return dp_result_dropped_steps(h_.get(), b, c, n); });
    }
    DpCostBreakdown costs() const {
        DpCostBreakdown c{};
        check(dp_result_costs(h_.get(), &c));
        return c;
    }
    DpPlanMetrics metrics() const {
        DpPlanMetrics m{};
        check(dp_result_metrics(h_.get(), &m));
        return m;
    }
    float length() const {
        float l = 0;
        check(dp_result_length(h_.get(), &l));
        return l;
    }
    /// Arc length from the start to curve parameter t (e.g. a waypoint's curve_t), metres.
    float length_at(float t) const {
        float l = 0;
        check(dp_result_length_at(h_.get(), t, &l));
        return l;
    }
    /// Position and tangent at curve parameter t.
    std::pair<DpVec3, DpVec3> evaluate(float t) const {
        DpVec3 p{}, d{};
        check(dp_result_evaluate(h_.get(), t, &p, &d));
        return {p, d};
    }
    /// Position and unit tangent at arc length s metres.
    std::pair<DpVec3, DpVec3> evaluate_at_length(float s) const {
        DpVec3 p{}, d{};
        check(dp_result_evaluate_at_length(h_.get(), s, &p, &d));
        return {p, d};
    }
    /// Arc length (metres) of the curve's point nearest to `point`: where to resume the
    /// creature after a handover (dp_result_length_nearest).
    float length_nearest(DpVec3 point) const {
        float s = 0;
        check(dp_result_length_nearest(h_.get(), point, &s, nullptr));
        return s;
    }
    /// The C handle, e.g. for DpReplanRequest::creature_curve; owned by this object.
    const DpResult* get() const noexcept { return h_.get(); }

private:
    detail::Handle<DpResult, dp_result_free> h_;
};

namespace detail {
/// Runs a std::function progress callback for the C API. C frames cannot unwind, so an
/// exception it throws is kept, the call is cancelled, and the wrapper rethrows it after.
struct Progress {
    const std::function<bool(float)>* callback;
    std::exception_ptr error;
    static uint32_t call(void* userdata, float fraction) noexcept {
        auto* p = static_cast<Progress*>(userdata);
        try {
            return (*p->callback)(fraction) ? 1u : 0u;
        } catch (...) {
            p->error = std::current_exception();
            return 0u;
        }
    }
};
}  // namespace detail

#if defined(DRAGONPATH_ONNX)
/// The learned location predictor (paper section 4) on ONNX Runtime: location images in,
/// per-action compatibility in [0, 1] out. Immutable once loaded.
class Predictor {
public:
    /// Loads a full predictor model (contract a: image → per-action values), or with
    /// `head_path` a backbone and its `dragonpath train-head` head (contract b).
    /// `ort_library` is the ONNX Runtime shared library, empty for $ORT_DYLIB_PATH; a missing
    /// or incompatible one throws DP_STATUS_ERR_UNAVAILABLE. One runtime per process: the
    /// first library loaded stays. Paths are UTF-8.
    static Predictor load(const std::string& model_path, const std::string& head_path = {},
                          const std::string& ort_library = {}) {
        DpPredictor* p = nullptr;
        check(dp_predictor_load(model_path.c_str(), head_path.empty() ? nullptr : head_path.c_str(),
                                ort_library.empty() ? nullptr : ort_library.c_str(), &p));
        return Predictor(p);
    }
    /// The model's input size in pixels and its number of actions (output columns).
    struct Info {
        uint32_t width;
        uint32_t height;
        uint32_t action_count;
    };
    Info info() const {
        Info i{};
        check(dp_predictor_info(h_.get(), &i.width, &i.height, &i.action_count));
        return i;
    }
    /// The name of output column `index` (< info().action_count).
    std::string action_name(uint32_t index) const {
        return detail::fetch_string([&](char* b, size_t c, size_t* n) { return dp_predictor_action_name(h_.get(), index, b, c, n); });
    }
    /// Every column's name, in column order: the action names for Scene::apply_location_values.
    std::vector<std::string> action_names() const {
        return detail::names(info().action_count, [&](uint32_t i) { return action_name(i); });
    }
    /// The model's (and head's) file name and checksum: the `source` for
    /// Scene::apply_location_values when the engine ran this predictor in batches itself.
    std::string source() const {
        return detail::fetch_string([&](char* b, size_t c, size_t* n) { return dp_predictor_source(h_.get(), b, c, n); });
    }
    /// Runs the model on `image_count` RGB8 images of `width × height` (one after another, rows
    /// top to bottom; resized to the model's input in the library): image_count ×
    /// action_count values in [0, 1], image by image.
    std::vector<float> predict(const uint8_t* rgb, uint32_t width, uint32_t height, size_t image_count) const {
        if (image_count == 0) return {};
        std::vector<float> v(image_count * info().action_count);
        size_t n = 0;
        check(dp_predictor_predict(h_.get(), rgb, width, height, image_count, v.data(), v.size(), &n));
        v.resize(n);
        return v;
    }
    /// predict() over every image in `rgb`, whose size must be a multiple of width × height × 3.
    std::vector<float> predict(const std::vector<uint8_t>& rgb, uint32_t width, uint32_t height) const {
        const size_t one = static_cast<size_t>(width) * height * 3;
        detail::require(one > 0 && rgb.size() % one == 0,
                        std::to_string(rgb.size()) + " bytes are not whole " + std::to_string(width) + " x " +
                            std::to_string(height) + " RGB8 images");
        return predict(rgb.data(), width, height, rgb.size() / one);
    }
    const DpPredictor* get() const noexcept { return h_.get(); }

private:
    explicit Predictor(DpPredictor* p) : h_(p) {}
    detail::Handle<DpPredictor, dp_predictor_free> h_;
};
#endif

/// A baked scene.
class Scene {
public:
    static Scene load_file(const std::string& path) {
        DpScene* s = nullptr;
        check(dp_scene_load_file(path.c_str(), &s));
        return Scene(s);
    }
    static Scene load_memory(const std::vector<uint8_t>& bytes) {
        DpScene* s = nullptr;
        check(dp_scene_load_memory(bytes.data(), bytes.size(), &s));
        return Scene(s);
    }
#if defined(DRAGONPATH_BAKE)
    /// The bake defaults (dp_bake_params_default).
    static DpBakeParams bake_params_default() {
        DpBakeParams p{};
        check(dp_bake_params_default(&p));
        return p;
    }
    /// Bakes engine geometry (see DpBakeMesh); `params` may be null for defaults. The wrapper
    /// sets both struct_size fields.
    static Scene bake(DpBakeMesh mesh, const DpBakeParams* params = nullptr) {
        mesh.struct_size = sizeof mesh;
        DpBakeParams p{};
        if (params) {
            p = *params;
            p.struct_size = sizeof p;
        }
        DpScene* s = nullptr;
        check(dp_scene_bake(&mesh, params ? &p : nullptr, nullptr, nullptr, &s));
        return Scene(s);
    }
    /// Locations to learn compatibility from (paper section 4): `images_per_voxel` (1..=64)
    /// per finest-voxel footprint of every open surface leaf, each with the camera to render
    /// its location image from. Deterministic.
    std::vector<DpLocationSample> sample_locations(uint32_t images_per_voxel = 1) const {
        return detail::fetch<DpLocationSample>([&](DpLocationSample* b, size_t c, size_t* n) {
            return dp_scene_sample_locations(h_.get(), images_per_voxel, b, c, n);
        });
    }
    /// One location image from the built-in CPU renderer (label colours, simple shading):
    /// width × height RGB8, rows top to bottom. For engines without their own render; an
    /// engine's own render is closer to what a model was trained on.
    std::vector<uint8_t> render_location(const DpLocationSample& sample, uint32_t width, uint32_t height) const {
        std::vector<uint8_t> rgb(static_cast<size_t>(width) * height * 3);
        check(dp_scene_render_location(h_.get(), &sample, width, height, rgb.data(), rgb.size()));
        return rgb;
    }
    /// render_location() for every sample, one image after another: the buffer predict() takes.
    std::vector<uint8_t> render_locations(const std::vector<DpLocationSample>& samples, uint32_t width, uint32_t height) const {
        const size_t one = static_cast<size_t>(width) * height * 3;
        std::vector<uint8_t> rgb(one * samples.size());
        for (size_t i = 0; i < samples.size(); ++i)
            check(dp_scene_render_location(h_.get(), &samples[i], width, height, rgb.data() + i * one, one));
        return rgb;
    }
    /// A new scene whose compatibility is the per-leaf mean (paper eq. 3) of values the
    /// engine computed per sample itself (its own model on its own renders): `values` holds
    /// action_names.size() values in [0, 1] per sample, sample by sample; `source` (may be
    /// empty) is recorded as their provenance. Leaves without samples get 0. This scene is
    /// unchanged.
    Scene apply_location_values(const std::vector<DpLocationSample>& samples, const std::vector<float>& values,
                                const std::vector<std::string>& action_names, const std::string& source = {}) const {
        detail::require(action_names.size() <= UINT32_MAX && values.size() == samples.size() * action_names.size(),
                        std::to_string(values.size()) + " values for " + std::to_string(samples.size()) + " samples of " +
                            std::to_string(action_names.size()) + " actions");
        std::vector<const char*> names;
        for (const std::string& n : action_names) names.push_back(n.c_str());
        DpScene* s = nullptr;
        check(dp_scene_apply_location_values(h_.get(), samples.data(), samples.size(), values.data(),
                                             static_cast<uint32_t>(names.size()), names.data(),
                                             source.empty() ? nullptr : source.c_str(), &s));
        return Scene(s);
    }
#endif
#if defined(DRAGONPATH_ONNX)
    /// A new scene whose compatibility comes from `predictor` (paper section 4): one RGB8 image
    /// of width × height per sample of sample_locations(), in that order (render_locations()
    /// or the engine's own renders); they run in batches and each leaf gets the mean over its
    /// samples (eq. 3). Runs on the calling thread. `progress` (may be empty) gets the
    /// fraction done after each batch and returns false to cancel (DP_STATUS_ERR_CANCELLED);
    /// an exception it throws cancels the call and is rethrown. This scene is unchanged.
    Scene predict(const Predictor& predictor, const std::vector<DpLocationSample>& samples, const std::vector<uint8_t>& rgb,
                  uint32_t width, uint32_t height, const std::function<bool(float)>& progress = {}) const {
        detail::require(rgb.size() == static_cast<size_t>(width) * height * 3 * samples.size(),
                        std::to_string(rgb.size()) + " bytes for " + std::to_string(samples.size()) + " images of " +
                            std::to_string(width) + " x " + std::to_string(height) + " RGB8");
        detail::Progress p{&progress, nullptr};
        DpScene* s = nullptr;
        DpStatus st = dp_scene_predict(h_.get(), predictor.get(), samples.data(), samples.size(), rgb.data(), width, height,
                                       progress ? &detail::Progress::call : nullptr, &p, &s);
        if (p.error) std::rethrow_exception(p.error);
        check(st);
        return Scene(s);
    }
#endif
    void save(const std::string& path) const { check(dp_scene_save(h_.get(), path.c_str())); }
    /// Saves the scene stored by regions of about `region_size_m` metres (file version 3): the
    /// file a Stream streams.
    void save_regions(const std::string& path, float region_size_m = 64.0f) const {
        check(dp_scene_save_regions(h_.get(), path.c_str(), region_size_m));
    }
    DpSceneInfo info() const {
        DpSceneInfo i{};
        i.struct_size = sizeof i;
        check(dp_scene_info(h_.get(), &i));
        return i;
    }
    uint32_t find_action(const std::string& name) const {
        uint32_t a = 0;
        check(dp_scene_find_action(h_.get(), name.c_str(), &a));
        return a;
    }
    float compatibility_at(DpVec3 p, uint32_t action) const {
        float z = 0;
        check(dp_scene_compatibility_at(h_.get(), p, action, &z));
        return z;
    }
    /// The name of action `index` (< info().action_count).
    std::string action_name(uint32_t index) const {
        return detail::fetch_string([&](char* b, size_t c, size_t* n) { return dp_scene_action_name(h_.get(), index, b, c, n); });
    }
    /// The name of label `index` (a DpPointInfo, DpSegmentHit or DpLeafInfo label; 255 is "no
    /// label" and throws).
    std::string label_name(uint32_t index) const {
        return detail::fetch_string([&](char* b, size_t c, size_t* n) { return dp_scene_label_name(h_.get(), index, b, c, n); });
    }
    /// Every action name, in index order.
    std::vector<std::string> action_names() const {
        return detail::names(info().action_count, [&](uint32_t i) { return action_name(i); });
    }
    /// The surface leaves for debug overlays (DP_LEAF_* flags), compatibility for `action`,
    /// visibility from `pose` (or -1 without one).
    std::vector<DpLeafInfo> export_surface_leaves(uint32_t action, const DpPose* pose = nullptr) const {
        return detail::fetch<DpLeafInfo>([&](DpLeafInfo* b, size_t c, size_t* n) {
            return dp_scene_export_surface_leaves(h_.get(), pose, action, b, c, n);
        });
    }
    /// What point `p` is (leaf, DP_LEAF_* flags, flyable, label); the distance to solid
    /// geometry is searched up to `clearance_cap_m` metres (0: not searched, the cheapest).
    DpPointInfo query_point(DpVec3 p, float clearance_cap_m = 0.0f) const {
        DpPointInfo i{};
        check(dp_scene_query_point(h_.get(), p, clearance_cap_m, &i));
        return i;
    }
    /// The first solid leaf the segment `from`–`to` enters (`hit` = 0 if none).
    DpSegmentHit first_hit(DpVec3 from, DpVec3 to) const {
        DpSegmentHit h{};
        check(dp_scene_first_hit(h_.get(), from, to, &h));
        return h;
    }
    /// Where the scene is on Earth: the WGS84 latitude, longitude (degrees) and ellipsoidal
    /// height (metres) of scene (0, 0, 0), around which the scene is x east, y up, z south;
    /// nullopt for a scene not made from geographic data.
    std::optional<DpGeoFrame> geo_frame() const {
        DpGeoFrame g{};
        DpStatus s = dp_scene_geo_frame(h_.get(), &g);
        if (s == DP_STATUS_ERR_NOT_FOUND) return std::nullopt;
        check(s);
        return g;
    }
    /// Scene coordinates (metres, x east, y up, z south) of a WGS84 position (degrees, metres
    /// above the ellipsoid). Throws Error with DP_STATUS_ERR_NOT_FOUND without a geo frame.
    DpVec3d geo_to_scene(double lat_deg, double lon_deg, double height_m) const {
        DpVec3d p{};
        check(dp_scene_geo_to_scene(h_.get(), lat_deg, lon_deg, height_m, &p));
        return p;
    }
    /// The WGS84 position of a scene point (metres, x east, y up, z south); the inverse of
    /// geo_to_scene. Throws Error with DP_STATUS_ERR_NOT_FOUND without a geo frame.
    DpGeoFrame scene_to_geo(DpVec3d p) const {
        DpGeoFrame g{};
        check(dp_scene_scene_to_geo(h_.get(), p, &g));
        return g;
    }
    /// A new scene that is this one with the geo frame `frame` (nullopt: none); this scene is
    /// unchanged.
    Scene with_geo_frame(const std::optional<DpGeoFrame>& frame) const {
        DpScene* s = nullptr;
        check(dp_scene_with_geo_frame(h_.get(), frame ? &*frame : nullptr, &s));
        return Scene(s);
    }
    DpScene* get() const noexcept { return h_.get(); }

private:
#if defined(DRAGONPATH_LIVE)
    friend class World;
#endif
    explicit Scene(DpScene* s) : h_(s) {}
    friend class Stream;
    detail::Handle<DpScene, dp_scene_free> h_;
};

/// A scene stored by region streamed around the user: only the regions within a radius of the
/// focus are in memory, loaded on a background thread.
class Stream {
public:
    /// The stream defaults (dp_stream_params_default), to change before opening.
    static DpStreamParams params_default() {
        DpStreamParams p{};
        check(dp_stream_params_default(&p));
        return p;
    }
    /// Opens `path` (saved with Scene::save_regions or `dragonpath bake --region-size`) with
    /// `params`, or the defaults if null (struct_size is set by the wrapper).
    explicit Stream(const std::string& path, const DpStreamParams* params = nullptr) {
        DpStreamParams p{};
        if (params) {
            p = *params;
            p.struct_size = sizeof p;
        }
        DpStream* h = nullptr;
        check(dp_stream_open(path.c_str(), params ? &p : nullptr, &h));
        h_ = detail::Handle<DpStream, dp_stream_free>(h);
    }
    Stream(const std::string& path, const DpStreamParams& params) : Stream(path, &params) {}
    /// Moves the focus (the user's position, metres): cheap, call it every frame.
    void set_focus(DpVec3 p) { check(dp_stream_set_focus(h_.get(), p)); }
    /// What the stream holds now.
    DpStreamStats stats() const {
        DpStreamStats s{};
        s.struct_size = sizeof s;
        check(dp_stream_stats(h_.get(), &s));
        return s;
    }
    /// Blocks until the regions around the last focus are loaded (tests and tools only).
    bool wait_settled(uint32_t timeout_ms) const {
        uint32_t done = 0;
        check(dp_stream_wait_settled(h_.get(), timeout_ms, &done));
        return done != 0;
    }
    /// The loaded part of the scene now (regions not loaded are solid leaves).
    Scene scene() const {
        DpScene* s = nullptr;
        check(dp_stream_scene(h_.get(), &s));
        return Scene(s);
    }
    DpStream* get() const noexcept { return h_.get(); }

private:
    detail::Handle<DpStream, dp_stream_free> h_;
};

#if defined(DRAGONPATH_LIVE)
/// A live world: mesh chunks (a headset's spatial map) and moving obstacles, updated while
/// planners run. Thread-safe; planners created on it keep it alive.
class World {
public:
    /// The world defaults (dp_world_params_default), to change before constructing.
    static DpWorldParams params_default() {
        DpWorldParams p{};
        check(dp_world_params_default(&p));
        return p;
    }
    /// An empty world with `params`, or the defaults if null (struct_size is set by the wrapper).
    explicit World(const DpWorldParams* params = nullptr) {
        DpWorldParams p{};
        if (params) {
            p = *params;
            p.struct_size = sizeof p;
        }
        DpWorld* h = nullptr;
        check(dp_world_create(params ? &p : nullptr, &h));
        h_ = detail::Handle<DpWorld, dp_world_free>(h);
    }
    /// An empty world with `params` (e.g. params_default() changed).
    explicit World(const DpWorldParams& params) : World(&params) {}

    /// Adds or replaces chunk `id`: `positions` 3 floats per vertex, `indices` 3 per triangle,
    /// `labels` one per triangle or empty for the world's default label. Rebuilds the nodes the
    /// chunk touches on the calling thread (keep it off the render thread).
    DpUpdateInfo update_chunk(uint64_t id, const std::vector<float>& positions, const std::vector<uint32_t>& indices,
                              const std::vector<uint8_t>& labels = {}) {
        if (positions.size() % 3 != 0 || indices.size() % 3 != 0)
            throw Error(DP_STATUS_ERR_INVALID_ARGUMENT, "chunk " + std::to_string(id) + ": " +
                                                            std::to_string(positions.size()) + " position floats and " +
                                                            std::to_string(indices.size()) + " indices are not multiples of 3");
        const size_t vertices = positions.size() / 3, triangles = indices.size() / 3;
        if (!labels.empty() && labels.size() != triangles)
            throw Error(DP_STATUS_ERR_INVALID_ARGUMENT, "chunk " + std::to_string(id) + ": " + std::to_string(labels.size()) +
                                                            " labels for " + std::to_string(triangles) + " triangles");
        if (vertices > UINT32_MAX || triangles > UINT32_MAX)
            throw Error(DP_STATUS_ERR_LIMIT, "chunk " + std::to_string(id) + ": too many vertices or triangles");
        DpUpdateInfo info{};
        check(dp_world_update_chunk(h_.get(), id, positions.data(), static_cast<uint32_t>(vertices), indices.data(),
                                    static_cast<uint32_t>(triangles), labels.empty() ? nullptr : labels.data(), &info));
        return info;
    }
    /// Removes chunk `id` (throws if the world has none).
    DpUpdateInfo remove_chunk(uint64_t id) {
        DpUpdateInfo info{};
        check(dp_world_remove_chunk(h_.get(), id, &info));
        return info;
    }

    /// A ball: centre, radius (metres).
    static DpObstacle sphere(DpVec3 center, float radius_m) {
        DpObstacle o{};
        o.kind = DP_OBSTACLE_KIND_SPHERE;
        o.a = center;
        o.radius_m = radius_m;
        return o;
    }
    /// A capsule from `a` to `b` (a standing person: feet to head), radius (metres).
    static DpObstacle capsule(DpVec3 a, DpVec3 b, float radius_m) {
        DpObstacle o{};
        o.kind = DP_OBSTACLE_KIND_CAPSULE;
        o.a = a;
        o.b = b;
        o.radius_m = radius_m;
        return o;
    }
    /// A box: centre, half extents (metres), rotation (unit quaternion).
    static DpObstacle box(DpVec3 center, DpVec3 half_extents, DpQuat rotation) {
        DpObstacle o{};
        o.kind = DP_OBSTACLE_KIND_BOX;
        o.a = center;
        o.b = half_extents;
        o.rotation = rotation;
        return o;
    }
    /// Adds obstacle `id` or moves it (struct_size is set by the wrapper); cheap, every frame.
    void set_obstacle(uint64_t id, DpObstacle o) {
        o.struct_size = sizeof o;
        check(dp_world_set_obstacle(h_.get(), id, &o));
    }
    /// Removes obstacle `id` (throws if there is none).
    void remove_obstacle(uint64_t id) { check(dp_world_remove_obstacle(h_.get(), id)); }

    /// The world's scene now: an immutable snapshot that later updates do not change.
    Scene scene() const {
        DpScene* s = nullptr;
        check(dp_world_scene(h_.get(), &s));
        return Scene(s);
    }
    /// The scene version (+1 per chunk update) and the obstacle version (+1 per obstacle change).
    struct Versions {
        uint64_t scene;
        uint64_t obstacles;
    };
    Versions versions() const {
        Versions v{};
        check(dp_world_versions(h_.get(), &v.scene, &v.obstacles));
        return v;
    }
    /// What point `p` is now, obstacles included; the distance to solid geometry is searched up
    /// to `clearance_cap_m` metres (0: not searched, the cheapest, as Scene::query_point).
    DpPointInfo query_point(DpVec3 p, float clearance_cap_m = 0.0f) const {
        DpPointInfo i{};
        check(dp_world_query_point(h_.get(), p, clearance_cap_m, &i));
        return i;
    }
    DpWorld* get() const noexcept { return h_.get(); }

private:
    detail::Handle<DpWorld, dp_world_free> h_;
};
#endif

/// A planner with its own worker thread.
class Planner {
public:
    /// The paper's defaults (dp_planner_params_default), to change before constructing.
    static DpPlannerParams params_default() {
        DpPlannerParams p{};
        check(dp_planner_params_default(&p));
        return p;
    }
    /// A planner with `params`, or the defaults if null (struct_size is set by the wrapper).
    explicit Planner(const Scene& scene, const DpPlannerParams* params = nullptr) {
        DpPlannerParams p{};
        if (params) {
            p = *params;
            p.struct_size = sizeof p;
        }
        DpPlanner* h = nullptr;
        check(dp_planner_create(scene.get(), params ? &p : nullptr, &h));
        h_ = detail::Handle<DpPlanner, dp_planner_free>(h);
    }
    /// A planner with `params` (e.g. params_default() changed).
    Planner(const Scene& scene, const DpPlannerParams& params) : Planner(scene, &params) {}
#if defined(DRAGONPATH_LIVE)
    /// A planner on a live world: each request plans on the world (scene and obstacles) as it
    /// is when the worker starts it; `params` or the defaults if null (struct_size is set by
    /// the wrapper). The planner keeps the world alive.
    explicit Planner(const World& world, const DpPlannerParams* params = nullptr) {
        DpPlannerParams p{};
        if (params) {
            p = *params;
            p.struct_size = sizeof p;
        }
        DpPlanner* h = nullptr;
        check(dp_planner_create_live(world.get(), params ? &p : nullptr, &h));
        h_ = detail::Handle<DpPlanner, dp_planner_free>(h);
    }
    /// A planner on a live world with `params`.
    Planner(const World& world, const DpPlannerParams& params) : Planner(world, &params) {}
#endif
    /// A planner on a streaming scene: each request plans on the regions loaded when it starts
    /// (DP_RESULT_UNKNOWN_NEARBY in the metrics' flags when some within D_max were not). The
    /// planner keeps the stream alive.
    explicit Planner(const Stream& stream, const DpPlannerParams* params = nullptr) {
        DpPlannerParams p{};
        if (params) {
            p = *params;
            p.struct_size = sizeof p;
        }
        DpPlanner* h = nullptr;
        check(dp_planner_create_streaming(stream.get(), params ? &p : nullptr, &h));
        h_ = detail::Handle<DpPlanner, dp_planner_free>(h);
    }
    /// A planner on a streaming scene with `params`.
    Planner(const Stream& stream, const DpPlannerParams& params) : Planner(stream, &params) {}
    void set_story(const std::vector<uint32_t>& actions) {
        check(dp_planner_set_story(h_.get(), actions.data(), actions.size(), nullptr, nullptr));
    }
    /// A story of action indices written in place, `set_story({sit})` included (a one-element
    /// list would otherwise be ambiguous with the Step overload).
    void set_story(std::initializer_list<uint32_t> actions) { set_story(std::vector<uint32_t>(actions)); }
    /// A story step: an action and, optionally, the position it is fixed at (paper 6.3).
    struct Step {
        uint32_t action;
        bool fixed = false;
        DpVec3 position{};
    };
    /// Sets a story with some actions fixed in place.
    void set_story(const std::vector<Step>& steps) {
        std::vector<uint32_t> actions;
        std::vector<DpVec3> positions;
        std::vector<uint8_t> mask;
        for (const Step& s : steps) {
            actions.push_back(s.action);
            positions.push_back(s.position);
            mask.push_back(s.fixed ? 1 : 0);
        }
        check(dp_planner_set_story(h_.get(), actions.data(), actions.size(), positions.data(), mask.data()));
    }
    /// Queues a replan (struct_size is set by the wrapper); see dp_planner_request_replan for
    /// actions_done and the creature.
    uint64_t request(DpReplanRequest r) {
        r.struct_size = sizeof r;
        uint64_t t = 0;
        check(dp_planner_request_replan(h_.get(), &r, &t));
        return t;
    }
    DpJobState poll(uint64_t t) const {
        uint32_t s = 0;
        check(dp_planner_poll(h_.get(), t, &s));
        return static_cast<DpJobState>(s);
    }
    DpJobState wait(uint64_t t, uint32_t timeout_ms) const {
        uint32_t s = 0;
        check(dp_planner_wait(h_.get(), t, timeout_ms, &s));
        return static_cast<DpJobState>(s);
    }
    void cancel(uint64_t t) { check(dp_planner_cancel(h_.get(), t)); }
    Result take_result(uint64_t t) const {
        DpResult* r = nullptr;
        check(dp_planner_take_result(h_.get(), t, &r));
        return Result(r);
    }
    /// Is `result`'s curve, from arc length `from_length_m` on, still flyable in the planner's
    /// scene now (a live planner: the world's geometry and obstacles)? Call it when
    /// World::versions() changes; replan when `blocked`.
    DpBlockCheck check_result(const Result& result, float from_length_m = 0.0f) const {
        DpBlockCheck c{};
        check(dp_planner_check_result(h_.get(), result.get(), from_length_m, &c));
        return c;
    }

private:
    detail::Handle<DpPlanner, dp_planner_free> h_;
};

}  // namespace dragonpath
