#include "app/command.h"
#include "io/error.h"

namespace aerograsp {

void RegisterInfoCommand(CLI::App& app, RunFunction* run) {
  app.add_subcommand("info", "(not yet implemented)")->callback([run] {
    *run = [](CommandContext&) -> int { throw Error("info is not implemented yet"); };
  });
}

}  // namespace aerograsp
