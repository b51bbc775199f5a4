// snakeik._core: the nanobind bindings of the C++ core (cpp/).  Declarations only: each function checks the
// shapes it is given (so no call can read or write outside its arrays), releases the GIL and calls the core.
// Validation of values (NaN, limits, options) stays in Python (snakeik.model.validate).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "snakeik/aim.hpp"
#include "snakeik/aim_long.hpp"
#include "snakeik/cspace.hpp"
#include "snakeik/exact_batch.hpp"
#include "snakeik/exact_long.hpp"
#include "snakeik/exact_search.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/follow.hpp"
#include "snakeik/geometry.hpp"
#include "snakeik/kinematics.hpp"
#include "snakeik/mesh.hpp"
#include "snakeik/mesh_field.hpp"
#include "snakeik/teleop.hpp"
#include "snakeik/topp.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using In1 = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using In2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using In3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Faces = nb::ndarray<const std::int64_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
template <class T>
using Out = nb::ndarray<nb::numpy, T>;

// A new numpy array of `size` values of T, shaped `shape`, owned by Python.
template <class T>
Out<T> new_array(std::initializer_list<std::size_t> shape) {
    std::size_t size = 1;
    for (std::size_t s : shape) size *= s;
    T* data = new T[size > 0 ? size : 1];
    nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<T*>(p); });
    return Out<T>(data, shape.size(), shape.begin(), owner);
}

void need_size(const In1& a, std::size_t size, const char* name) {
    if (a.shape(0) != size)
        throw std::invalid_argument(std::string(name) + " must have " + std::to_string(size) + " values, got " +
                                    std::to_string(a.shape(0)));
}

// Copies `a` (size values) into out[0 .. size).
void copy_into(const In1& a, std::size_t size, const char* name, double* out) {
    need_size(a, size, name);
    for (std::size_t k = 0; k < size; ++k) out[k] = a.data()[k];
}

void need_columns(const In2& a, std::size_t cols, const char* name) {
    if (a.shape(1) != cols)
        throw std::invalid_argument(std::string(name) + " must have " + std::to_string(cols) + " columns, got " +
                                    std::to_string(a.shape(1)));
}

// The outputs of a batch of exact solves for `targets (count, 3)` with `reference (1 or count, n)` (shapes checked)
// and the BatchIO that points the core at them.
struct Batch {
    std::size_t count;
    Out<double> q, tip, err;
    Out<std::int8_t> status;
    snakeik::BatchIO io;

    Batch(const In2& targets, const In2& reference, std::size_t n)
        : count(checked_count(targets, reference, n)),
          q(new_array<double>({count, n})),
          tip(new_array<double>({count, 3})),
          err(new_array<double>({count})),
          status(new_array<std::int8_t>({count})) {
        io.targets = targets.data();
        io.reference = reference.data();
        io.ref_rows = reference.shape(0);
        io.q = q.data();
        io.tip = tip.data();
        io.error_mm = err.data();
        io.status = status.data();
    }

    static std::size_t checked_count(const In2& targets, const In2& reference, std::size_t n) {
        need_columns(targets, 3, "targets");
        need_columns(reference, n, "reference");
        const std::size_t count = targets.shape(0);
        if (reference.shape(0) != 1 && reference.shape(0) != count)
            throw std::invalid_argument("reference must have 1 row or one row per target");
        return count;
    }
};

// The outputs of a batch of aim solves for targets (count, 3), directions (count, 3) and reference (1 or count,
// n + 1): joints and stage (shapes checked).
struct AimBatch {
    std::size_t count;
    Out<double> q, s, tip, axis, err, err_rad, clear;
    Out<int> sols;
    Out<std::int8_t> status;
    snakeik::AimBatchIO io;

    AimBatch(const In2& targets, const In2& directions, const In2& reference, std::size_t n)
        : count(checked_count(targets, directions, reference, n)),
          q(new_array<double>({count, n})),
          s(new_array<double>({count})),
          tip(new_array<double>({count, 3})),
          axis(new_array<double>({count, 3})),
          err(new_array<double>({count})),
          err_rad(new_array<double>({count})),
          clear(new_array<double>({count})),
          sols(new_array<int>({count})),
          status(new_array<std::int8_t>({count})) {
        io.targets = targets.data();
        io.directions = directions.data();
        io.reference = reference.data();
        io.ref_rows = reference.shape(0);
        io.q = q.data();
        io.s = s.data();
        io.tip = tip.data();
        io.axis = axis.data();
        io.error_mm = err.data();
        io.error_rad = err_rad.data();
        io.clearance_mm = clear.data();
        io.solutions = sols.data();
        io.status = reinterpret_cast<signed char*>(status.data());
    }

    static std::size_t checked_count(const In2& targets, const In2& directions, const In2& reference, std::size_t n) {
        need_columns(targets, 3, "targets");
        need_columns(directions, 3, "directions");
        need_columns(reference, n + 1, "reference");
        const std::size_t count = targets.shape(0);
        if (directions.shape(0) != count) throw std::invalid_argument("directions must have one row per target");
        if (reference.shape(0) != 1 && reference.shape(0) != count)
            throw std::invalid_argument("reference must have 1 row or one row per target");
        return count;
    }

    nb::tuple result() const { return nb::make_tuple(q, s, tip, axis, err, err_rad, clear, sols, status); }
};

// The spheres of a solver's options (SearchOptions, LongOptions, AimOptions): centers (m, 3) and radii (m,) mm,
// checked, and the links' capsule radius, mm.
template <class Options>
void set_spheres(Options& opt, const In2& centers, const In1& radii, double link_radius) {
    need_columns(centers, 3, "centers");
    need_size(radii, centers.shape(0), "radii");
    opt.centers = centers.data();
    opt.radii = radii.data();
    opt.spheres = centers.shape(0);
    opt.link_radius = link_radius;
}

// The options of an aim solve: criterion, tolerances, spheres centers (m, 3) and radii (m,) mm, link radius.
snakeik::AimOptions aim_options(snakeik::Criterion criterion, double tol_mm, double tol_rad, const In2& centers,
                                const In1& radii, double link_radius, bool nearest) {
    snakeik::AimOptions opt;
    set_spheres(opt, centers, radii, link_radius);
    opt.criterion = criterion;
    opt.tol_mm = tol_mm;
    opt.tol_rad = tol_rad;
    opt.nearest = nearest;
    return opt;
}

// The meshes of a search (shapes checked): the lists outlive the call they are arguments of.
snakeik::MeshSet mesh_set(const std::vector<const snakeik::Mesh*>& meshes,
                          const std::vector<const snakeik::MeshField*>& fields, const std::vector<double>& pose,
                          double tolerance_mm) {
    for (const snakeik::Mesh* mesh : meshes)
        if (mesh == nullptr) throw std::invalid_argument("meshes must not hold None");
    if (!fields.empty() && fields.size() != meshes.size())
        throw std::invalid_argument("fields must be empty or one per mesh");
    for (const snakeik::MeshField* field : fields)
        if (field == nullptr) throw std::invalid_argument("fields must not hold None");
    snakeik::MeshSet set;
    set.meshes = meshes.data();
    set.count = meshes.size();
    set.tolerance_mm = tolerance_mm;
    set.fields = fields.empty() ? nullptr : fields.data();
    if (!pose.empty()) {  // row-major 4x4: the meshes' frame from the points' frame
        if (pose.size() != 16) throw std::invalid_argument("mesh_pose must have 16 values (a 4x4)");
        set.moved = true;
        for (std::size_t r = 0; r < 3; ++r) {
            for (std::size_t c = 0; c < 3; ++c) set.rotation[3 * r + c] = pose[4 * r + c];
            set.translation[r] = pose[4 * r + 3];
        }
    }
    return set;
}

using MeshList = std::vector<const snakeik::Mesh*>;
using FieldList = std::vector<const snakeik::MeshField*>;

using BatchFn = void (*)(const snakeik::Chain&, std::size_t, const double*, double*, std::size_t);

template <BatchFn fn>
Out<double> kinematics(const snakeik::Chain& chain, const In2& q, std::size_t per_row, std::size_t threads,
                       std::initializer_list<std::size_t> row_shape) {
    need_columns(q, chain.n(), "q");
    const std::size_t count = q.shape(0);
    std::size_t size_check = 1;
    for (std::size_t s : row_shape) size_check *= s;
    if (size_check != per_row) throw std::logic_error("row shape");
    Out<double> out = row_shape.size() == 1   ? new_array<double>({count, row_shape.begin()[0]})
                      : row_shape.size() == 2 ? new_array<double>({count, row_shape.begin()[0], row_shape.begin()[1]})
                                              : new_array<double>({count, row_shape.begin()[0], row_shape.begin()[1],
                                                                   row_shape.begin()[2]});
    {
        nb::gil_scoped_release release;
        fn(chain, count, q.data(), out.data(), threads);
    }
    return out;
}

}  // namespace

NB_MODULE(_core, m) {
    m.doc() = "The compiled core of snakeik (C++17): kinematics and the exact IK solvers.";
    m.attr("NEAREST_RADIUS") = snakeik::kNearestRadius;

    nb::enum_<snakeik::Status>(m, "Status")
        .value("REACHED", snakeik::Status::Reached)
        .value("UNREACHABLE", snakeik::Status::Unreachable)
        .value("COLLISION", snakeik::Status::Collision)
        .value("OUTSIDE_LIMITS", snakeik::Status::OutsideLimits);

    nb::class_<snakeik::Chain>(m, "Chain", "A DH chain: columns a, alpha, d, theta_offset, lower, upper; base 4x4.")
        .def(nb::init<>())
        .def_rw("a", &snakeik::Chain::a)
        .def_rw("alpha", &snakeik::Chain::alpha)
        .def_rw("d", &snakeik::Chain::d)
        .def_rw("theta_offset", &snakeik::Chain::theta_offset)
        .def_rw("lower", &snakeik::Chain::lower)
        .def_rw("upper", &snakeik::Chain::upper)
        .def_rw("base", &snakeik::Chain::base)
        .def_prop_ro("n", &snakeik::Chain::n);

    m.def(
        "fk_tip",
        [](const snakeik::Chain& c, const In2& q, std::size_t threads) {
            return kinematics<snakeik::fk_tip_batch>(c, q, 3, threads, {3});
        },
        "chain"_a, "q"_a, "threads"_a = 1, "Tips (N, 3) mm of configurations q (N, n) rad.");
    m.def(
        "fk_points",
        [](const snakeik::Chain& c, const In2& q, std::size_t threads) {
            return kinematics<snakeik::fk_points_batch>(c, q, 3 * (c.n() + 1), threads, {c.n() + 1, 3});
        },
        "chain"_a, "q"_a, "threads"_a = 1, "Base, joint origins and tip (N, n + 1, 3) mm.");
    m.def(
        "fk_frames",
        [](const snakeik::Chain& c, const In2& q, std::size_t threads) {
            return kinematics<snakeik::fk_frames_batch>(c, q, 16 * (c.n() + 1), threads, {c.n() + 1, 4, 4});
        },
        "chain"_a, "q"_a, "threads"_a = 1, "Frames (N, n + 1, 4, 4), mm.");
    m.def(
        "jacobian",
        [](const snakeik::Chain& c, const In2& q, std::size_t threads) {
            return kinematics<snakeik::jacobian_batch>(c, q, 3 * c.n(), threads, {3, c.n()});
        },
        "chain"_a, "q"_a, "threads"_a = 1, "Position Jacobians (N, 3, n) mm/rad.");

    // ------------------------------------------------------------------ the 2-/4-link exact solver
    nb::class_<snakeik::ShortModel>(m, "ShortModel", "Constants of a 2- or 4-link lead module (ExactModel).")
        .def_ro("n", &snakeik::ShortModel::n)
        .def_ro("full_turn", &snakeik::ShortModel::full_turn)
        .def_ro("binding", &snakeik::ShortModel::binding)
        .def_ro("wide", &snakeik::ShortModel::wide)
        .def_ro("L", &snakeik::ShortModel::L)
        .def_ro("umin", &snakeik::ShortModel::umin)
        .def_ro("umax", &snakeik::ShortModel::umax)
        .def_ro("scale", &snakeik::ShortModel::scale)
        .def_ro("tol_floor_mm", &snakeik::ShortModel::tol_floor_mm)
        .def_ro("lipschitz_mm", &snakeik::ShortModel::lipschitz_mm);
    m.def(
        "short_model",
        [](const snakeik::Chain& c) {
            snakeik::ShortModel model;
            if (!snakeik::make_short_model(c, model))
                throw std::invalid_argument("chain is not a supported 2- or 4-link lead module");
            return model;
        },
        "chain"_a, "The exact solver's constants of a 2- or 4-link chain (ValueError if unsupported).");
    m.def(
        "solve_short_closest",
        [](const snakeik::ShortModel& model, const In2& targets, const In2& reference, double tol_mm, bool tracking,
           std::size_t threads) {
            const auto n = static_cast<std::size_t>(model.n);
            Batch b(targets, reference, n);
            snakeik::ClosestOptions opt;
            opt.tol_mm = tol_mm;
            opt.tracking = tracking;
            {
                nb::gil_scoped_release release;
                snakeik::solve_short_closest_batch(model, b.count, b.io, opt, threads);
            }
            return nb::make_tuple(b.q, b.tip, b.err, b.status);
        },
        "model"_a, "targets"_a, "reference"_a, "tol_mm"_a, "tracking"_a, "threads"_a = 1,
        "Criterion 'closest' for targets (N, 3) mm: (q (N, n), tip (N, 3), error_mm (N,), status (N,) int8).");
    m.def(
        "solve_short_one",
        [](const snakeik::ShortModel& model, const In1& target, const In1& reference, double tol_mm, bool tracking) {
            const auto n = static_cast<std::size_t>(model.n);
            need_size(target, 3, "target");
            need_size(reference, n, "reference");
            auto values = new_array<double>({n + 4});
            snakeik::ClosestOptions opt;
            opt.tol_mm = tol_mm;
            opt.tracking = tracking;
            const snakeik::ShortAnswer ans = snakeik::solve_short_closest(model, target.data(), reference.data(), opt);
            double* v = values.data();
            for (std::size_t k = 0; k < n; ++k) v[k] = ans.q[k];
            for (std::size_t k = 0; k < 3; ++k) v[n + k] = ans.tip[k];
            v[n + 3] = ans.error_mm;
            return nb::make_tuple(values, static_cast<int>(ans.status));
        },
        "model"_a, "target"_a, "reference"_a, "tol_mm"_a, "tracking"_a,
        "Criterion 'closest' for one target (3,) mm, the function a batch row calls: (values (n + 4,) = q, tip, "
        "error_mm; status int).  Keeps the GIL (one target: releasing it would cost more than the solve).");

    // ------------------------------------------------------------------ the 2-/4-link search (criteria, samples, limits)
    nb::enum_<snakeik::Criterion>(m, "Criterion")
        .value("CLOSEST", snakeik::Criterion::Closest)
        .value("LIMITS", snakeik::Criterion::Limits)
        .value("CLEARANCE", snakeik::Criterion::Clearance);
    m.attr("DEFAULT_SAMPLES") = snakeik::kDefaultSamples;
    nb::class_<snakeik::ShortLimits>(m, "ShortLimits",
                                     "The chain and the nearest-point grid of a 2- or 4-link module's limits.")
        .def_prop_ro("grid_count", [](const snakeik::ShortLimits& l) { return l.count; });
    m.def(
        "short_limits",
        [](const snakeik::Chain& c, const snakeik::ShortModel& model) {
            if (c.n() != static_cast<std::size_t>(model.n))
                throw std::invalid_argument("chain and model have different numbers of joints");
            return snakeik::make_short_limits(c, model);
        },
        "chain"_a, "model"_a, "What the search needs of the chain `model` was made from (its grid for binding limits).");
    m.def(
        "solve_short_search",
        [](const snakeik::ShortModel& model, const snakeik::ShortLimits& limits, const In2& targets,
           const In2& reference, snakeik::Criterion criterion, int samples, double tol_mm, bool tracking,
           const In2& centers, const In1& radii, double link_radius, std::size_t threads,
           const std::vector<const snakeik::Mesh*>& meshes, double mesh_tolerance_mm,
           const std::vector<const snakeik::MeshField*>& fields, const std::vector<double>& mesh_pose,
           bool bounded) {
            const auto n = static_cast<std::size_t>(model.n);
            if (samples < 0) throw std::invalid_argument("samples must be >= 0");
            if (limits.chain.n() != n) throw std::invalid_argument("limits are of another model");
            snakeik::SearchOptions opt;
            set_spheres(opt, centers, radii, link_radius);
            Batch b(targets, reference, n);
            opt.criterion = criterion;
            opt.samples = samples;
            opt.tol_mm = tol_mm;
            opt.tracking = tracking;
            opt.bounded = bounded;
            const snakeik::MeshSet set = mesh_set(meshes, fields, mesh_pose, mesh_tolerance_mm);
            opt.meshes = &set;
            {
                nb::gil_scoped_release release;
                snakeik::solve_short_search_batch(model, limits, b.count, b.io, opt, threads);
            }
            return nb::make_tuple(b.q, b.tip, b.err, b.status);
        },
        "model"_a, "limits"_a, "targets"_a, "reference"_a, "criterion"_a, "samples"_a, "tol_mm"_a, "tracking"_a,
        "centers"_a, "radii"_a, "link_radius"_a, "threads"_a = 1, "meshes"_a = std::vector<const snakeik::Mesh*>{},
        "mesh_tolerance_mm"_a = 0.0, "fields"_a = std::vector<const snakeik::MeshField*>{},
        "mesh_pose"_a = std::vector<double>{}, "bounded"_a = false,
        "Criteria 'closest', 'limits' and 'clearance' (spheres: centers (m, 3), radii (m,) mm; meshes, their "
        "clearance by their fields when given, else the path of mesh_tolerance_mm; link_radius mm) "
        "with samples and any joint ranges for targets (N, 3) mm: (q (N, n), tip (N, 3), error_mm (N,), status "
        "(N,) int8); bounded: the teleoperation tick's bounded work with binding limits (SearchOptions::bounded).");

    // ------------------------------------------------------------------ aiming: position + tool axis
    nb::class_<snakeik::AimModel>(m, "AimModel", "A 4-link lead module with its insertion stage (aim.hpp).")
        .def_ro("ins_lo", &snakeik::AimModel::ins_lo)
        .def_ro("ins_hi", &snakeik::AimModel::ins_hi);
    m.def(
        "aim_model",
        [](const snakeik::Chain& c, double ins_lo, double ins_hi) {
            snakeik::AimModel model;
            if (!snakeik::make_aim_model(c, ins_lo, ins_hi, model))
                throw std::invalid_argument("chain is not a 4-link module of the exact solver's form, or ins_lo > ins_hi");
            return model;
        },
        "chain"_a, "ins_lo"_a, "ins_hi"_a, "The aiming model of a 4-link chain and its insertion limits (mm).");
    m.attr("DEFAULT_AIM_SAMPLES") = snakeik::kDefaultAimSamples;
    m.def(
        "aim_short_all",
        [](const snakeik::AimModel& model, const In1& target, const In1& direction, double s_lo, double s_hi,
           int samples) {
            need_size(target, 3, "target");
            need_size(direction, 3, "direction");
            snakeik::AimPose poses[snakeik::kMaxAimSolutions];
            const int found = snakeik::aim_short_all(model, target.data(), direction.data(), s_lo, s_hi, samples,
                                                     poses, snakeik::kMaxAimSolutions);
            const auto keep = static_cast<std::size_t>(found < snakeik::kMaxAimSolutions ? found : snakeik::kMaxAimSolutions);
            auto out = new_array<double>({keep, 5});
            for (std::size_t i = 0; i < keep; ++i) {
                for (std::size_t k = 0; k < 4; ++k) out.data()[5 * i + k] = poses[i].q[k];
                out.data()[5 * i + 4] = poses[i].s;
            }
            return nb::make_tuple(out, found);
        },
        "model"_a, "target"_a, "direction"_a, "s_lo"_a, "s_hi"_a, "samples"_a,
        "Every exact pose for target (3,) mm and direction (3,) (base frame) with the stage in [s_lo, s_hi]: "
        "(poses (k, 5) = q1..q4 rad, s mm; the count found).");
    m.def(
        "aim_short",
        [](const snakeik::AimModel& model, const In2& targets, const In2& directions, const In2& reference,
           snakeik::Criterion criterion, int samples, double tol_mm, double tol_rad, const In2& centers,
           const In1& radii, double link_radius, bool nearest, std::size_t threads, const MeshList& meshes,
           const FieldList& fields, const std::vector<double>& mesh_pose) {
            AimBatch b(targets, directions, reference, 4);
            snakeik::AimOptions opt = aim_options(criterion, tol_mm, tol_rad, centers, radii, link_radius, nearest);
            opt.samples = samples;
            const snakeik::MeshSet set = mesh_set(meshes, fields, mesh_pose, 0.0);
            opt.meshes = &set;
            {
                nb::gil_scoped_release release;
                snakeik::aim_short_batch(model, b.count, b.io, opt, threads);
            }
            return b.result();
        },
        "model"_a, "targets"_a, "directions"_a, "reference"_a, "criterion"_a, "samples"_a, "tol_mm"_a, "tol_rad"_a,
        "centers"_a, "radii"_a, "link_radius"_a, "nearest"_a = true, "threads"_a = 1, "meshes"_a = MeshList{},
        "fields"_a = FieldList{}, "mesh_pose"_a = std::vector<double>{},
        "Position + tool axis for targets (N, 3) mm and unit directions (N, 3) (base frame), reference (1 or N, 5): "
        "spheres centers (m, 3), radii (m,) mm (base frame), link_radius mm; nearest: descend to the nearest pose "
        "where none reaches the target (else the reference): (q (N, 4), s (N,), tip (N, 3), "
        "axis (N, 3), error_mm (N,), error_rad (N,), clearance_mm (N,), solutions (N,) int, status (N,) int8).");

    nb::class_<snakeik::AimLongModel>(m, "AimLongModel", "A lead module of 2n >= 6 links for aiming (aim_long.hpp).")
        .def_ro("n", &snakeik::AimLongModel::n)
        .def_ro("stage", &snakeik::AimLongModel::stage);
    m.attr("AIM_LONG_MAX_LINKS") = snakeik::kAimLongMaxLinks;
    m.def(
        "aim_long_model",
        [](const snakeik::Chain& c, bool stage, double ins_lo, double ins_hi, double s0) {
            snakeik::AimLongModel model;
            if (!snakeik::make_aim_long_model(c, stage, ins_lo, ins_hi, s0, model))
                throw std::invalid_argument("chain has no links, more than 16, a zero last link, or ins_lo > ins_hi");
            return model;
        },
        "chain"_a, "stage"_a, "ins_lo"_a, "ins_hi"_a, "s0"_a,
        "The aiming model of a longer chain: the stage solved (within ins_lo..ins_hi, mm) or fixed at s0.");
    m.def(
        "aim_long",
        [](const snakeik::AimLongModel& model, const In2& targets, const In2& directions, const In2& reference,
           snakeik::Criterion criterion, double tol_mm, double tol_rad, const In2& centers, const In1& radii,
           double link_radius, bool nearest, std::size_t threads, const MeshList& meshes, const FieldList& fields,
           const std::vector<double>& mesh_pose) {
            AimBatch b(targets, directions, reference, static_cast<std::size_t>(model.n));
            snakeik::AimOptions opt = aim_options(criterion, tol_mm, tol_rad, centers, radii, link_radius, nearest);
            const snakeik::MeshSet set = mesh_set(meshes, fields, mesh_pose, 0.0);
            opt.meshes = &set;
            {
                nb::gil_scoped_release release;
                snakeik::aim_long_batch(model, b.count, b.io, opt, threads);
            }
            return b.result();
        },
        "model"_a, "targets"_a, "directions"_a, "reference"_a, "criterion"_a, "tol_mm"_a, "tol_rad"_a, "centers"_a,
        "radii"_a, "link_radius"_a, "nearest"_a = true, "threads"_a = 1, "meshes"_a = MeshList{},
        "fields"_a = FieldList{}, "mesh_pose"_a = std::vector<double>{},
        "Position + tool axis for a longer chain: targets (N, 3) mm, directions (N, 3), reference (1 or N, n + 1) "
        "= joints rad and stage mm: (q (N, n), s, tip, axis, error_mm, error_rad, clearance_mm, solutions, status).");

    // ------------------------------------------------------------------ the teleoperation tick
    nb::class_<snakeik::Teleop>(m, "Teleop", "One teleoperation loop: exact IK closest to the reference, then the "
                                             "velocity/acceleration clamp and the obstacle guard (teleop.hpp).")
        .def(
            "__init__",
            [](snakeik::Teleop* self, int kind, const snakeik::ShortModel* short_model,
               const snakeik::ShortLimits* short_limits, const snakeik::LongModel* long_model, double rate_hz,
               const In1& vmax, const In1& amax, const In1& lower, const In1& upper, bool reference_goal,
               double tol_mm, int long_steps, bool base_identity, const In1& base_pose, const In2& centers,
               const In1& radii, double required_mm, const In1& reach, const In1& a, const In1& d, const In1& ca,
               const In1& sa, const In1& off, const In1& base_rot, const In1& base_pt, const In1& q0,
               const std::vector<const snakeik::MeshField*>& fields, double link_radius) {
                const std::size_t n = vmax.shape(0);
                if (n == 0 || n > static_cast<std::size_t>(snakeik::kTeleopMaxJoints))
                    throw std::invalid_argument("vmax must have 1.." + std::to_string(snakeik::kTeleopMaxJoints) +
                                                " values");
                if (!(rate_hz > 0.0)) throw std::invalid_argument("rate_hz must be > 0");
                snakeik::TeleopConfig cfg;
                cfg.n = static_cast<int>(n);
                cfg.rate_hz = rate_hz;
                copy_into(vmax, n, "vmax", cfg.vmax);
                copy_into(amax, n, "amax", cfg.amax);
                copy_into(lower, n, "lower", cfg.lower);
                copy_into(upper, n, "upper", cfg.upper);
                cfg.reference_goal = reference_goal;
                cfg.tol_mm = tol_mm;
                cfg.long_steps = long_steps;
                cfg.base_identity = base_identity;
                copy_into(base_pose, 16, "base_pose", cfg.base_pose);
                need_columns(centers, 3, "centers");
                need_size(radii, centers.shape(0), "radii");
                cfg.centers.assign(centers.data(), centers.data() + 3 * centers.shape(0));
                cfg.radii.assign(radii.data(), radii.data() + radii.shape(0));
                cfg.required_mm = required_mm;
                for (const snakeik::MeshField* field : fields)
                    if (field == nullptr) throw std::invalid_argument("fields must not hold None");
                cfg.fields = fields;
                cfg.link_radius = link_radius;
                copy_into(reach, n, "reach", cfg.reach);
                copy_into(a, n, "a", cfg.a);
                copy_into(d, n, "d", cfg.d);
                copy_into(ca, n, "ca", cfg.ca);
                copy_into(sa, n, "sa", cfg.sa);
                copy_into(off, n, "off", cfg.off);
                copy_into(base_rot, 9, "base_rot", cfg.base_rot);
                copy_into(base_pt, 3, "base_pt", cfg.base_pt);
                need_size(q0, n, "q0");
                const auto solver = static_cast<snakeik::TeleopSolver>(kind);
                if (solver == snakeik::TeleopSolver::LongClosest) {
                    if (long_model == nullptr || static_cast<std::size_t>(long_model->n) != n)
                        throw std::invalid_argument("kind LONG_CLOSEST needs the robot's long_model");
                    new (self) snakeik::Teleop(cfg, *long_model, q0.data());
                } else if (solver == snakeik::TeleopSolver::ShortClosest || solver == snakeik::TeleopSolver::ShortSearch) {
                    if (short_model == nullptr || short_limits == nullptr || static_cast<std::size_t>(short_model->n) != n)
                        throw std::invalid_argument("a short kind needs the robot's short_model and short_limits");
                    new (self) snakeik::Teleop(cfg, *short_model, *short_limits, solver, q0.data());
                } else {
                    throw std::invalid_argument("kind must be 0 (short closest), 1 (short search) or 2 (long closest)");
                }
            },
            "kind"_a, "short_model"_a.none(), "short_limits"_a.none(), "long_model"_a.none(), "rate_hz"_a, "vmax"_a,
            "amax"_a, "lower"_a, "upper"_a, "reference_goal"_a, "tol_mm"_a, "long_steps"_a, "base_identity"_a,
            "base_pose"_a, "centers"_a, "radii"_a, "required_mm"_a, "reach"_a, "a"_a, "d"_a, "ca"_a, "sa"_a, "off"_a,
            "base_rot"_a, "base_pt"_a, "q0"_a, "fields"_a = std::vector<const snakeik::MeshField*>{},
            "link_radius"_a = 0.0, nb::keep_alive<1, 28>())
        .def(
            "step",
            [](snakeik::Teleop& t, const In1& target) {
                need_size(target, 3, "target");
                t.step(target.data());
                const auto n = static_cast<std::size_t>(t.n());
                auto q = new_array<double>({n});
                for (std::size_t k = 0; k < n; ++k) q.data()[k] = t.q()[k];
                return q;
            },
            "target"_a, "One tick toward target (3,) mm, world frame: the new command (n,) rad.")
        .def(
            "reset",
            [](snakeik::Teleop& t, const In1& q0) {
                need_size(q0, static_cast<std::size_t>(t.n()), "q0");
                t.reset(q0.data());
            },
            "q0"_a)
        .def(
            "clearance_mm",
            [](const snakeik::Teleop& t, const In1& q) {
                need_size(q, static_cast<std::size_t>(t.n()), "q");
                return t.clearance_mm(q.data());
            },
            "q"_a)
        .def_prop_ro("q", [](const snakeik::Teleop& t) { return std::vector<double>(t.q(), t.q() + t.n()); })
        .def_prop_ro("v", [](const snakeik::Teleop& t) { return std::vector<double>(t.v(), t.v() + t.n()); })
        .def_prop_ro("goal", [](const snakeik::Teleop& t) { return std::vector<double>(t.goal(), t.goal() + t.n()); })
        .def_prop_ro("status", [](const snakeik::Teleop& t) { return static_cast<int>(t.status()); })
        .def_prop_ro("reachable", &snakeik::Teleop::reachable)
        .def_prop_ro("error_mm", &snakeik::Teleop::error_mm)
        .def_prop_ro("ticks", &snakeik::Teleop::ticks);

    // ------------------------------------------------------------------ distance geometry
    m.def(
        "capsule_sphere_clearance",
        [](const In3& points, const In2& centers, const In1& radii, double link_radius, std::size_t threads) {
            if (points.shape(2) != 3 || points.shape(1) < 2)
                throw std::invalid_argument("points must have shape (N, k >= 2, 3)");
            need_columns(centers, 3, "centers");
            need_size(radii, centers.shape(0), "radii");
            const std::size_t count = points.shape(0), k = points.shape(1), mm = centers.shape(0);
            auto out = new_array<double>({count, k - 1, mm});
            {
                nb::gil_scoped_release release;
                snakeik::capsule_sphere_clearance_batch(count, k, points.data(), mm, centers.data(), radii.data(),
                                                        link_radius, out.data(), threads);
            }
            return out;
        },
        "points"_a, "centers"_a, "radii"_a, "link_radius"_a = 0.0, "threads"_a = 1,
        "Signed clearance (N, k - 1, m) mm of every link capsule of chains (N, k, 3) to every sphere.");
    m.def(
        "point_polyline_distance",
        [](const In2& points, const In2& curve) {
            need_columns(points, 3, "points");
            need_columns(curve, 3, "curve");
            if (curve.shape(0) < 1) throw std::invalid_argument("curve must have at least 1 point");
            const std::size_t count = points.shape(0);
            auto out = new_array<double>({count});
            {
                nb::gil_scoped_release release;
                snakeik::point_polyline_distance(count, points.data(), curve.shape(0), curve.data(), out.data());
            }
            return out;
        },
        "points"_a, "curve"_a, "Distance (N,) mm of points (N, 3) to the polyline curve (M, 3).");

    // ------------------------------------------------------------------ configurations and certified edges
    nb::class_<snakeik::ConfigSpace>(m, "ConfigSpace", "Clearance of configurations and certified edges among "
                                                       "spheres and meshes (cspace.hpp).")
        .def(
            "__init__",
            [](snakeik::ConfigSpace* self, const snakeik::Chain& chain, const In2& centers, const In1& radii,
               const std::vector<const snakeik::MeshField*>& fields, double link_radius, const In1& lo,
               const In1& hi, const In1& reach, double required_mm, double sweep_tol_mm) {
                const std::size_t n = chain.n();
                need_columns(centers, 3, "centers");
                need_size(radii, centers.shape(0), "radii");
                need_size(lo, n, "lo");
                need_size(hi, n, "hi");
                need_size(reach, n, "reach");
                for (const snakeik::MeshField* field : fields)
                    if (field == nullptr) throw std::invalid_argument("fields must not hold None");
                auto* cs = new (self) snakeik::ConfigSpace();
                cs->chain = chain;
                cs->centers.assign(centers.data(), centers.data() + 3 * centers.shape(0));
                cs->radii.assign(radii.data(), radii.data() + radii.shape(0));
                cs->fields = fields;
                cs->link_radius = link_radius;
                cs->lo.assign(lo.data(), lo.data() + n);
                cs->hi.assign(hi.data(), hi.data() + n);
                cs->reach.assign(reach.data(), reach.data() + n);
                cs->required_mm = required_mm;
                cs->sweep_tol_mm = sweep_tol_mm;
            },
            "chain"_a, "centers"_a, "radii"_a, "fields"_a, "link_radius"_a, "lo"_a, "hi"_a, "reach"_a,
            "required_mm"_a, "sweep_tol_mm"_a, nb::keep_alive<1, 5>())
        .def(
            "clearance",
            [](const snakeik::ConfigSpace& cs, const In2& q, std::size_t threads) {
                need_columns(q, cs.chain.n(), "q");
                const std::size_t count = q.shape(0);
                auto out = new_array<double>({count});
                {
                    nb::gil_scoped_release release;
                    snakeik::config_clearance_batch(cs, count, q.data(), out.data(), threads);
                }
                return out;
            },
            "q"_a, "threads"_a = 1, "Smallest capsule clearance (B,) mm of configurations q (B, n) rad.")
        .def(
            "edges_valid",
            [](const snakeik::ConfigSpace& cs, const In2& a, const In2& b, int initial, std::size_t threads) {
                if (initial < 1) throw std::invalid_argument("initial must be >= 1");
                need_columns(a, cs.chain.n(), "a");
                need_columns(b, cs.chain.n(), "b");
                if (a.shape(0) != b.shape(0)) throw std::invalid_argument("a and b must have the same rows");
                const std::size_t count = a.shape(0);
                auto out = new_array<std::uint8_t>({count});
                {
                    nb::gil_scoped_release release;
                    snakeik::edges_valid_batch(cs, count, a.data(), b.data(), initial, out.data(), threads);
                }
                return out;
            },
            "a"_a, "b"_a, "initial"_a = 32, "threads"_a = 1, "Whether each edge a (E, n) -> b (E, n) is certified valid (E,) uint8.");

    // ------------------------------------------------------------------ time-optimal path parametrisation
    m.def(
        "topp_ra",
        [](const In1& grid, const In2& dq, const In2& ddq, const In1& vmax, const In1& amax, double x_start,
           double x_end) {
            const std::size_t points = grid.shape(0), d = vmax.shape(0);
            if (dq.shape(0) != points || ddq.shape(0) != points)
                throw std::invalid_argument("dq and ddq must have one row per grid point");
            need_columns(dq, d, "dq");
            need_columns(ddq, d, "ddq");
            need_size(amax, d, "amax");
            auto sd = new_array<double>({points});
            snakeik::ToppStatus status;
            {
                nb::gil_scoped_release release;
                snakeik::ToppWork work;
                status = snakeik::topp_ra(points, d, grid.data(), dq.data(), ddq.data(), vmax.data(), amax.data(),
                                          x_start, x_end, sd.data(), work);
            }
            return nb::make_tuple(sd, static_cast<int>(status));
        },
        "grid"_a, "dq"_a, "ddq"_a, "vmax"_a, "amax"_a, "x_start"_a = 0.0, "x_end"_a = 0.0,
        "TOPP-RA under joint velocity and acceleration limits (topp.hpp): (sd (N + 1,) path velocities, status: "
        "0 ok, 1 uncontrollable, 2 bad input).");

    // ------------------------------------------------------------------ follow-the-lead
    nb::class_<snakeik::FollowLead>(m, "FollowLead", "Follow-the-lead module steps of one snake along one path "
                                                     "(follow.hpp).")
        .def(
            "__init__",
            [](snakeik::FollowLead* self, int kind, const snakeik::Chain& snake, int links_per_module,
               int lead_modules, double module_length, int gap, double gap_a1, double gap_a2, double gap_radius,
               const In2& path, const In1& cum, double tol_mm, int long_steps, snakeik::Criterion criterion,
               int samples, const snakeik::ShortModel* short_model, const snakeik::ShortLimits* short_limits,
               const snakeik::LongModel* long_model) {
                const std::size_t n = snake.n();
                if (links_per_module < 1 || lead_modules < 1 ||
                    static_cast<std::size_t>(lead_modules) * static_cast<std::size_t>(links_per_module) > n)
                    throw std::invalid_argument("lead_modules * links_per_module must be 1..the snake's links");
                need_columns(path, 3, "path");
                if (path.shape(0) < 2) throw std::invalid_argument("path must have at least 2 points");
                need_size(cum, path.shape(0), "cum");
                if (gap != 0 && gap != 1) throw std::invalid_argument("gap must be 0 (surface) or 1 (chord)");
                snakeik::FollowConfig cfg;
                cfg.snake = snake;
                cfg.links_per_module = links_per_module;
                cfg.lead_modules = lead_modules;
                cfg.module_length = module_length;
                cfg.gap = static_cast<snakeik::FollowGap>(gap);
                cfg.gap_a1 = gap_a1;
                cfg.gap_a2 = gap_a2;
                cfg.gap_radius = gap_radius;
                cfg.path.assign(path.data(), path.data() + 3 * path.shape(0));
                cfg.cum.assign(cum.data(), cum.data() + cum.shape(0));
                cfg.tol_mm = tol_mm;
                cfg.long_steps = long_steps;
                cfg.criterion = criterion;
                cfg.samples = samples;
                const int nl = lead_modules * links_per_module;
                const auto solver = static_cast<snakeik::FollowSolver>(kind);
                if (solver == snakeik::FollowSolver::LongClosest) {
                    if (long_model == nullptr || long_model->n != nl)
                        throw std::invalid_argument("kind LONG_CLOSEST needs the lead's long_model");
                    new (self) snakeik::FollowLead(cfg, *long_model);
                } else if (solver == snakeik::FollowSolver::ShortClosest ||
                           solver == snakeik::FollowSolver::ShortSearch) {
                    if (short_model == nullptr || short_limits == nullptr || short_model->n != nl)
                        throw std::invalid_argument("a short kind needs the lead's short_model and short_limits");
                    new (self) snakeik::FollowLead(cfg, *short_model, *short_limits, solver);
                } else if (solver == snakeik::FollowSolver::None) {
                    new (self) snakeik::FollowLead(cfg);
                } else {
                    throw std::invalid_argument("kind must be 0 (short closest), 1 (short search), 2 (long closest) "
                                                "or 3 (none)");
                }
            },
            "kind"_a, "snake"_a, "links_per_module"_a, "lead_modules"_a, "module_length"_a, "gap"_a, "gap_a1"_a,
            "gap_a2"_a, "gap_radius"_a, "path"_a, "cum"_a, "tol_mm"_a, "long_steps"_a, "criterion"_a, "samples"_a,
            "short_model"_a.none(), "short_limits"_a.none(), "long_model"_a.none())
        .def(
            "lead_frame",
            [](const snakeik::FollowLead& f, double s, const In1& q) {
                need_size(q, static_cast<std::size_t>(f.n()), "q");
                auto T = new_array<double>({4, 4});
                f.lead_frame(s, q.data(), T.data());
                return T;
            },
            "s"_a, "q"_a, "The lead's base frame (4, 4) at stage position s mm and angles q (n,) rad.")
        .def(
            "crossing",
            [](const snakeik::FollowLead& f, const In2& T, double u) {
                if (T.shape(0) != 4 || T.shape(1) != 4) throw std::invalid_argument("T must have shape (4, 4)");
                const snakeik::FollowCrossing c = f.crossing(T.data(), u);
                return nb::make_tuple(c.found, std::array<double, 3>{c.point[0], c.point[1], c.point[2]}, c.arc_mm);
            },
            "T"_a, "u"_a, "(found, point (3,) mm, arc mm): where the path leaves the lead's reach after arc u.")
        .def(
            "solve_at",
            [](snakeik::FollowLead& f, double s, const In1& q, double u, std::optional<In1> reference) {
                const auto n = static_cast<std::size_t>(f.n());
                need_size(q, n, "q");
                if (reference) need_size(*reference, static_cast<std::size_t>(f.lead_links()), "reference");
                auto out = new_array<double>({n});
                std::copy(q.data(), q.data() + n, out.data());
                const snakeik::FollowAnswer a = f.solve_at(s, out.data(), u, reference ? reference->data() : nullptr);
                return nb::make_tuple(a.via.found, out,
                                      std::array<double, 3>{a.via.point[0], a.via.point[1], a.via.point[2]},
                                      a.via.arc_mm, a.error_mm, static_cast<int>(a.status));
            },
            "s"_a, "q"_a, "u"_a, "reference"_a.none() = nb::none(),
            "(found, q, point, arc, error_mm, status): the via-point from arc u at state (s, q), the lead solved.")
        .def(
            "step",
            [](snakeik::FollowLead& f, double s, const In1& q, double u) {
                const auto n = static_cast<std::size_t>(f.n());
                need_size(q, n, "q");
                auto out = new_array<double>({n});
                std::copy(q.data(), q.data() + n, out.data());
                const snakeik::FollowAnswer a = f.step(s, out.data(), u);
                return nb::make_tuple(a.via.found, s, out,
                                      std::array<double, 3>{a.via.point[0], a.via.point[1], a.via.point[2]},
                                      a.via.arc_mm, a.error_mm, static_cast<int>(a.status));
            },
            "s"_a, "q"_a, "u"_a,
            "(found, s, q, point, arc, error_mm, status): one module step from (s, q), last via-point at arc u.")
        .def_prop_ro("n", &snakeik::FollowLead::n)
        .def_prop_ro("lead_base", &snakeik::FollowLead::lead_base)
        .def_prop_ro("kind", [](const snakeik::FollowLead& f) { return static_cast<int>(f.kind()); });

    // ------------------------------------------------------------------ the 2n-link exact solver
    nb::class_<snakeik::LongModel>(m, "LongModel", "Constants of a 2n-link lead module, 2n >= 6 (LongModel).")
        .def_ro("n", &snakeik::LongModel::n)
        .def_ro("full_turn", &snakeik::LongModel::full_turn)
        .def_ro("typed", &snakeik::LongModel::typed)
        .def_ro("scale", &snakeik::LongModel::scale)
        .def_ro("tol_floor_mm", &snakeik::LongModel::tol_floor_mm);
    m.def(
        "long_model",
        [](const snakeik::Chain& c) {
            snakeik::LongModel model;
            if (!snakeik::make_long_model(c, model))
                throw std::invalid_argument("chain is not a supported lead module of 2n >= 6 links");
            return model;
        },
        "chain"_a, "The 2n-link exact solver's constants of a chain (ValueError if unsupported).");
    nb::enum_<snakeik::LongCriterion>(m, "LongCriterion")
        .value("CLOSEST", snakeik::LongCriterion::Closest)
        .value("LIMITS", snakeik::LongCriterion::Limits)
        .value("CLEARANCE", snakeik::LongCriterion::Clearance)
        .value("BENDING", snakeik::LongCriterion::Bending);
    m.attr("MAX_LONG_SAMPLES") = snakeik::kMaxLongSamples;
    m.def(
        "solve_long",
        [](const snakeik::LongModel& model, const In2& targets, const In2& reference, snakeik::LongCriterion criterion,
           int steps, int samples, double tol_mm, const In2& centers, const In1& radii, double link_radius,
           std::size_t threads, const std::vector<const snakeik::Mesh*>& meshes, double mesh_tolerance_mm,
           const std::vector<const snakeik::MeshField*>& fields, const std::vector<double>& mesh_pose,
           bool bounded) {
            if (steps < 0 || steps > 1000) throw std::invalid_argument("steps must be in 0..1000");
            if (samples < 0 || samples > snakeik::kMaxLongSamples)
                throw std::invalid_argument("samples must be in 0..MAX_LONG_SAMPLES");
            snakeik::LongOptions opt;
            set_spheres(opt, centers, radii, link_radius);
            if (!meshes.empty() && static_cast<std::size_t>(model.n) + 1 > snakeik::kMeshSetMaxPoints)
                throw std::invalid_argument("meshes are measured for chains of at most 32 links");
            const auto n = static_cast<std::size_t>(model.n);
            Batch b(targets, reference, n);
            auto gap = new_array<double>({b.count});
            auto polished = new_array<std::uint8_t>({b.count});
            opt.criterion = criterion;
            opt.steps = steps;
            opt.samples = samples;
            opt.tol_mm = tol_mm;
            opt.bounded = bounded;
            const snakeik::MeshSet set = mesh_set(meshes, fields, mesh_pose, mesh_tolerance_mm);
            opt.meshes = &set;
            {
                nb::gil_scoped_release release;
                snakeik::solve_long_batch(model, b.count, b.io, opt, threads, gap.data(), polished.data());
            }
            return nb::make_tuple(b.q, b.tip, b.err, b.status, gap, polished);
        },
        "model"_a, "targets"_a, "reference"_a, "criterion"_a, "steps"_a, "samples"_a, "tol_mm"_a, "centers"_a,
        "radii"_a, "link_radius"_a, "threads"_a = 1, "meshes"_a = std::vector<const snakeik::Mesh*>{},
        "mesh_tolerance_mm"_a = 0.0, "fields"_a = std::vector<const snakeik::MeshField*>{},
        "mesh_pose"_a = std::vector<double>{}, "bounded"_a = false,
        "The 2n-link solver for targets (N, 3) mm, any criterion (clearance: spheres centers (m, 3), radii (m,) mm "
        "and meshes, link_radius mm), steps, tail samples and joint ranges: (q (N, n), tip (N, 3), error_mm (N,), "
        "status (N,) int8, workspace_gap_mm (N,), polished (N,) uint8); bounded: a tracking loop's bounded work "
        "with binding limits (LongOptions::bounded).");
    m.def(
        "solve_long_one",
        [](const snakeik::LongModel& model, const In1& target, const In1& reference, double tol_mm, int steps,
           bool bounded) {
            if (steps < 0 || steps > 1000) throw std::invalid_argument("steps must be in 0..1000");
            const auto n = static_cast<std::size_t>(model.n);
            need_size(target, 3, "target");
            need_size(reference, n, "reference");
            auto values = new_array<double>({n + 5});
            snakeik::ClosestOptions opt;
            opt.tol_mm = tol_mm;
            double* v = values.data();
            const snakeik::LongAnswer ans =
                snakeik::solve_long_closest(model, target.data(), reference.data(), opt, v, steps, bounded);
            for (std::size_t k = 0; k < 3; ++k) v[n + k] = ans.tip[k];
            v[n + 3] = ans.error_mm;
            v[n + 4] = ans.workspace_gap_mm;
            return nb::make_tuple(values, static_cast<int>(ans.status), ans.polished);
        },
        "model"_a, "target"_a, "reference"_a, "tol_mm"_a, "steps"_a = snakeik::kLongClosestSteps,
        "bounded"_a = false,
        "Criterion 'closest' for one target (3,) mm, the function a batch row calls: (values (n + 5,) = q, tip, "
        "error_mm, workspace_gap_mm; status int; polished bool); bounded: the teleoperation tick's bounded work "
        "with binding limits (LongOptions::bounded).  Keeps the GIL.");
    // ------------------------------------------------------------------ mesh obstacles
    nb::enum_<snakeik::MeshInterior>(m, "MeshInterior")
        .value("SURFACE", snakeik::MeshInterior::Surface)
        .value("SOLID", snakeik::MeshInterior::Solid)
        .value("FREE", snakeik::MeshInterior::Free);
    m.attr("MESH_DEPTH_TOL_MM") = snakeik::kMeshDepthTolMm;

    nb::class_<snakeik::Mesh>(m, "Mesh", "A triangle mesh with its box tree and pseudonormals (mesh.hpp).")
        .def(
            "__init__",
            [](snakeik::Mesh* self, const In2& vertices, const Faces& faces, snakeik::MeshInterior interior) {
                need_columns(vertices, 3, "vertices");
                if (faces.shape(1) != 3)
                    throw std::invalid_argument("faces must have 3 columns, got " + std::to_string(faces.shape(1)));
                new (self) snakeik::Mesh(vertices.data(), vertices.shape(0), faces.data(), faces.shape(0), interior);
            },
            "vertices"_a, "faces"_a, "interior"_a, "vertices (V, 3) mm, faces (F, 3) int64; builds the tree.")
        .def_prop_ro("vertex_count", &snakeik::Mesh::vertex_count)
        .def_prop_ro("face_count", &snakeik::Mesh::face_count)
        .def_prop_ro("interior", &snakeik::Mesh::interior)
        .def_prop_ro("volume", &snakeik::Mesh::volume, "Enclosed volume, mm^3.")
        .def(
            "signed_distance",
            [](const snakeik::Mesh& mesh, const In2& points, std::size_t threads) {
                need_columns(points, 3, "points");
                const std::size_t count = points.shape(0);
                auto out = new_array<double>({count});
                {
                    nb::gil_scoped_release release;
                    snakeik::signed_distance_batch(mesh, count, points.data(), out.data(), threads);
                }
                return out;
            },
            "points"_a, "threads"_a = 1, "Signed distances (N,) mm of points (N, 3) mm (> 0 free, < 0 obstacle).")
        .def(
            "polyline_clearance",
            [](const snakeik::Mesh& mesh, const In3& chains, double radius, double tolerance_mm, std::size_t threads,
               double relative) {
                if (chains.shape(2) != 3 || chains.shape(1) < 2)
                    throw std::invalid_argument("chains must have shape (N, k >= 2, 3)");
                const std::size_t count = chains.shape(0), k = chains.shape(1);
                auto out = new_array<double>({count, k - 1});
                {
                    nb::gil_scoped_release release;
                    snakeik::polyline_clearance_batch(mesh, count, k, chains.data(), radius, tolerance_mm, out.data(),
                                                      threads, relative);
                }
                return out;
            },
            "chains"_a, "radius"_a, "tolerance_mm"_a = 0.0, "threads"_a = 1, "relative"_a = 0.0,
            "Signed clearance (N, k - 1) mm of the capsules between consecutive points of chains (N, k, 3) mm "
            "(tolerance_mm > 0 or relative > 0: the conservative path, at most tolerance_mm + relative * distance "
            "below the exact value).");
    nb::class_<snakeik::MeshField>(m, "MeshField", "A conservative signed-distance field of a Mesh (mesh_field.hpp).")
        .def(nb::init<const snakeik::Mesh&, double, double, double>(), "mesh"_a, "spacing_mm"_a, "margin_mm"_a,
             "band_mm"_a, "Builds the grid (exact values within band_mm of the surface).")
        .def_prop_ro("spacing_mm", &snakeik::MeshField::spacing_mm)
        .def_prop_ro("band_mm", &snakeik::MeshField::band_mm)
        .def_prop_ro("node_count", &snakeik::MeshField::node_count)
        .def_prop_ro("exact_nodes", &snakeik::MeshField::exact_nodes)
        .def_prop_ro("error_mm", &snakeik::MeshField::error_mm, "Worst under-report near the surface, mm.")
        .def(
            "polyline_lower_bound",
            [](const snakeik::MeshField& field, const In3& chains, double radius, std::size_t threads) {
                if (chains.shape(2) != 3 || chains.shape(1) < 2)
                    throw std::invalid_argument("chains must have shape (N, k >= 2, 3)");
                const std::size_t count = chains.shape(0), k = chains.shape(1);
                auto out = new_array<double>({count, k - 1});
                {
                    nb::gil_scoped_release release;
                    snakeik::field_clearance_batch(field, count, k, chains.data(), radius, out.data(), threads);
                }
                return out;
            },
            "chains"_a, "radius"_a, "threads"_a = 1,
            "Lower bounds (N, k - 1) mm of the capsule clearances of chains (N, k, 3) mm.");
}
