/// \file
/// Stopping long work on request (Ctrl-C): a signal handler, or any thread, asks for a stop;
/// the long loops (BFGS iterations, track steps, reading and setting up large inputs) ask
/// `throw_if_stop_requested()` between steps, and `OutputFiles::commit` refuses to write once a
/// stop is asked, so that an interrupted run leaves no output behind.
#pragma once

#include "ffit/kernel/error.h"

namespace ffit {

/// The work was stopped on request: by `request_stop`, or by a call's callback returning false
/// (control.h).
class Interrupted : public Error {
 public:
  /// Stopped by `request_stop` ("interrupted").
  Interrupted() : Error("interrupted") {}
  /// Stopped so (its message).
  explicit Interrupted(const std::string& message) : Error(message) {}
};

/// Asks the running work to stop: all of it, in the whole process (for a signal handler; one call
/// is stopped by its own callback, `CallControl`). Async-signal-safe (it sets a lock-free atomic
/// flag).
void request_stop() noexcept;

/// Whether a stop was asked.
bool stop_requested() noexcept;

/// \throw Interrupted when a stop was asked, or when the controlled call this thread works for
/// was stopped by its callback (which it asks again where it was last asked some 50 ms ago).
void throw_if_stop_requested();

/// Forgets an earlier request (for tests and long-lived applications).
void clear_stop_request() noexcept;

} // namespace ffit
