#include "app/command.h"
#include "io/error.h"

namespace aerograsp {

void RegisterExportCommand(CLI::App& app, RunFunction* run) {
  app.add_subcommand("export", "(not yet implemented)")->callback([run] {
    *run = [](CommandContext&) -> int { throw Error("export is not implemented yet"); };
  });
}

}  // namespace aerograsp
