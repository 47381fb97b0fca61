// DragonPath C++17 wrapper: header-only RAII over dragonpath.h.
//
// Error model: exceptions. Every failing call throws dragonpath::Error, which carries the
// DpStatus and the library's message for it. Handles are move-only and free themselves.
// Thread-safety is the C API's: Scene and Result are immutable; Planner calls are thread-safe.
// Units metres, frame right-handed +Y up (see dragonpath.h).
#pragma once

#ifndef DRAGONPATH_BAKE
#define DRAGONPATH_BAKE 1
#endif
#include "dragonpath.h"

#include <cstdint>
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

template <typename T, typename F>
std::vector<T> fetch(F&& f) {
    size_t need = 0;
    DpStatus s = f(nullptr, 0, &need);
    if (s != DP_STATUS_ERR_BUFFER_TOO_SMALL && s != DP_STATUS_OK) check(s);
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

private:
    detail::Handle<DpResult, dp_result_free> h_;
};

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
    /// Bakes engine geometry (see DpBakeMesh); `params` may be null for defaults.
    static Scene bake(const DpBakeMesh& mesh, const DpBakeParams* params = nullptr) {
        DpScene* s = nullptr;
        check(dp_scene_bake(&mesh, params, nullptr, nullptr, &s));
        return Scene(s);
    }
    void save(const std::string& path) const { check(dp_scene_save(h_.get(), path.c_str())); }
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
    DpScene* get() const noexcept { return h_.get(); }

private:
    explicit Scene(DpScene* s) : h_(s) {}
    detail::Handle<DpScene, dp_scene_free> h_;
};

/// A planner with its own worker thread.
class Planner {
public:
    explicit Planner(const Scene& scene, const DpPlannerParams* params = nullptr) {
        DpPlanner* p = nullptr;
        check(dp_planner_create(scene.get(), params, &p));
        h_ = detail::Handle<DpPlanner, dp_planner_free>(p);
    }
    void set_story(const std::vector<uint32_t>& actions) {
        check(dp_planner_set_story(h_.get(), actions.data(), actions.size(), nullptr, nullptr));
    }
    uint64_t request(const DpReplanRequest& r) {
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

private:
    detail::Handle<DpPlanner, dp_planner_free> h_;
};

}  // namespace dragonpath
