#include "app/command.h"
#include "io/error.h"

namespace aerograsp {

void RegisterSynthCommand(CLI::App& app, RunFunction* run) {
  app.add_subcommand("synth", "(not yet implemented)")->callback([run] {
    *run = [](CommandContext&) -> int { throw Error("synth is not implemented yet"); };
  });
}

}  // namespace aerograsp
