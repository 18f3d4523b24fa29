#include "app/command.h"
#include "io/error.h"

namespace aerograsp {

void RegisterBenchPnpCommand(CLI::App& bench, RunFunction* run) {
  bench.add_subcommand("pnp", "(not yet implemented)")->callback([run] {
    *run = [](CommandContext&) -> int { throw Error("bench pnp is not implemented yet"); };
  });
}

}  // namespace aerograsp
