#pragma once
// SIGINT and SIGTERM for the commands that write outputs: the all-or-nothing rule holds for
// them as for failures (cli/run_outputs.hpp). handle_interrupts() blocks both signals in
// the calling thread, and so in every thread started after it (OpenCL's, OpenMP's, the
// loader's), and starts a thread that waits for them with sigwait: on either it removes the
// outputs every live RunOutputs recorded (after any write in progress has finished and been
// recorded, so no temporary file is left either), prints one line and exits 130 (SIGINT) or
// 143 (SIGTERM), the shell's 128 + signal number. Call it before any other thread starts.
namespace fwvr::cli {

void handle_interrupts();

}  // namespace fwvr::cli
