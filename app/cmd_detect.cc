#include "app/command.h"
#include "io/error.h"

namespace aerograsp {

void RegisterDetectCommand(CLI::App& app, RunFunction* run) {
  app.add_subcommand("detect", "(not yet implemented)")->callback([run] {
    *run = [](CommandContext&) -> int { throw Error("detect is not implemented yet"); };
  });
}

}  // namespace aerograsp
