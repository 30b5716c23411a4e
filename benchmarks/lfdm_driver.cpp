// The step loop of UW-SBEL's LFDM (github.com/uwsbel/low-fidelity-dynamic-models, MIT), timed for
// benchmarks/lfdm.py: the CPU 11-DoF model (or, built with -DLFDM_18DOF, the 18-DoF one) of the HMMWV on
// TMeasy tyres, stepped by its half-implicit solver (IntegrateStep) at dt = 1e-3 s from rest, under the
// manoeuvre of LFDM's demo_hmmwv_hi_step: throttle 0.5 and steering 0.1 (of the maximum steer), here from
// t = 0. No output is written inside the loop (I/O excluded); each repeat starts from the zero state.
//
//     lfdm_driver VEHICLE_JSON TIRE_JSON DURATION_S REPEATS
//
// prints one line of JSON: the model, the steps of a repeat, each repeat's wall seconds, and the final
// (x, y, psi, u, v, r) of the last repeat [m, m, rad, m/s, m/s, rad/s].
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#ifdef LFDM_18DOF
#include "dof18_halfImplicit.h"
#define MODEL "18dof"
using namespace d18;
typedef d18SolverHalfImplicit Solver;
#else
#include "dof11_halfImplicit.h"
#define MODEL "11dof"
using namespace d11;
typedef d11SolverHalfImplicit Solver;
#endif

int main(int argc, char** argv) {
    if (argc != 5) {
        std::fprintf(stderr, "usage: %s VEHICLE_JSON TIRE_JSON DURATION_S REPEATS\n", argv[0]);
        return 2;
    }
    const double duration = std::atof(argv[3]);
    const int repeats = std::atoi(argv[4]);
    const double dt = 1e-3;
    const double throttle = 0.5, steering = 0.1, braking = 0.0;

    Solver solver;
    solver.Construct(argv[1], argv[2]);
    solver.SetTimeStep(dt);
    const long steps = static_cast<long>(duration / dt + 0.5);

    std::vector<double> seconds;
    for (int r = 0; r < repeats; ++r) {
        VehicleState veh;
#ifdef LFDM_18DOF
        TMeasyState lf, rf, lr, rr;
        solver.Initialize(veh, lf, rf, lr, rr);
#else
        TMeasyState front, rear;
        solver.Initialize(veh, front, rear);
#endif
        double t = 0.0;
        auto start = std::chrono::steady_clock::now();
        for (long k = 0; k < steps; ++k)
            t = solver.IntegrateStep(t, throttle, steering, braking);
        auto end = std::chrono::steady_clock::now();
        seconds.push_back(std::chrono::duration<double>(end - start).count());
    }
    const VehicleState& s = solver.m_veh_state;
    std::printf("{\"model\": \"%s\", \"steps\": %ld, \"seconds\": [", MODEL, steps);
    for (size_t i = 0; i < seconds.size(); ++i)
        std::printf("%s%.9g", i ? ", " : "", seconds[i]);
    std::printf("], \"final\": [%.17g, %.17g, %.17g, %.17g, %.17g, %.17g]}\n", s._x, s._y, s._psi, s._u, s._v, s._wz);
    return 0;
}
