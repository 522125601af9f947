#include "runtime/alloc/allocator_base.h"
#include "runtime/alloc/backends.h"
#include "runtime/alloc/lca.h"

namespace flt {

namespace {

class LcaAllocator final : public AllocatorBase {
 public:
  const char* name() const override { return "lca"; }
  bool Configure(const ModelFile& model, const AllocatorConfig& config, std::string* error) {
    if (!linear_.Parse(model, error)) {
      *error = "lca: " + *error;
      return false;
    }
    return ConfigureBase(model, config, error);
  }

 private:
  Outcome Solve(const Step& s) noexcept override {
    Outcome o;
    linear_.Solve(s.w_cmd, s.lo, s.hi, &o.u);
    return o;
  }
  LinearBaseline linear_;
};

}  // namespace

std::unique_ptr<Allocator> MakeLcaAllocator(const ModelFile& model, const AllocatorConfig& config, std::string* error) {
  auto a = std::make_unique<LcaAllocator>();
  if (!a->Configure(model, config, error)) return nullptr;
  return a;
}

}  // namespace flt
