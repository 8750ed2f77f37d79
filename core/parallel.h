#pragma once
// A minimal parallel loop on std::thread shared by the renderer and the recognizer: tasks are
// handed out in order from a shared counter, so callers must make each task write its own outputs.

#include <functional>

namespace posebench {

// The number of threads to use: requested when > 0, else one per core (at least 1).
int ResolveThreadCount(int requested);

// Runs fn(task) for every task in [0, num_tasks) on `threads` threads, the calling thread
// included. The first exception thrown by fn is rethrown here after all threads have stopped.
void ParallelFor(int num_tasks, int threads, const std::function<void(int)>& fn);

}  // namespace posebench
