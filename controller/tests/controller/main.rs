//! The controller's tests (both levels, the queue, the arcs, the head unit's policy): one test binary.

mod arc_cases;
mod boundary_conditions;
mod discrete_qp;
mod merge_time;
mod merge_window;
mod plan_errors;
mod properties;
mod two_levels;
