#include "app/command.h"
#include "io/error.h"

namespace aerograsp {

void RegisterBenchDetectCommand(CLI::App& bench, RunFunction* run) {
  bench.add_subcommand("detect", "(not yet implemented)")->callback([run] {
    *run = [](CommandContext&) -> int { throw Error("bench detect is not implemented yet"); };
  });
}

}  // namespace aerograsp
