#include "io/progress.h"

#include "io/error.h"

namespace aerograsp {

void Progress::CheckCancelled() const {
  if (cancelled()) throw CancelledError();
}

void CheckCancelled(const Progress* p) {
  if (p) p->CheckCancelled();
}

}  // namespace aerograsp
