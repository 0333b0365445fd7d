#pragma once
// Counts calls to the global allocation functions of a test binary. Link
// allocation_counter.cpp into a binary of its own: it replaces operator new and
// delete for the whole program.
namespace calib::testing_support {

void start_counting_allocations();
// Stops counting and returns the number of allocations since the start.
long stop_counting_allocations();

}  // namespace calib::testing_support
