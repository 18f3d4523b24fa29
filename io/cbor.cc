#include "io/cbor.h"

#include <optional>
#include <set>

#include "io/error.h"
#include "io/text.h"

namespace aerograsp {
namespace {

using json = nlohmann::json;

// nlohmann's DOM builder with a nesting limit and a duplicate-key check.
class DepthLimitedSax {
 public:
  explicit DepthLimitedSax(json* root) : dom_(*root, true) {}
  bool null() { return dom_.null(); }
  bool boolean(bool v) { return dom_.boolean(v); }
  bool number_integer(json::number_integer_t v) { return dom_.number_integer(v); }
  bool number_unsigned(json::number_unsigned_t v) { return dom_.number_unsigned(v); }
  bool number_float(json::number_float_t v, const json::string_t& s) {
    return dom_.number_float(v, s);
  }
  bool string(json::string_t& v) { return dom_.string(v); }
  bool binary(json::binary_t& v) { return dom_.binary(v); }
  bool start_object(std::size_t n) {
    keys_.emplace_back();
    return Enter() && dom_.start_object(n);
  }
  bool key(json::string_t& v) {
    if (!keys_.back().insert(v).second) {
      duplicate_key_ = v;
      return false;
    }
    return dom_.key(v);
  }
  bool end_object() {
    --depth_;
    keys_.pop_back();
    return dom_.end_object();
  }
  bool start_array(std::size_t n) { return Enter() && dom_.start_array(n); }
  bool end_array() {
    --depth_;
    return dom_.end_array();
  }
  template <class Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& ex) {
    return dom_.parse_error(position, token, ex);
  }
  bool too_deep() const { return too_deep_; }
  const std::optional<std::string>& duplicate_key() const { return duplicate_key_; }

 private:
  bool Enter() {
    if (++depth_ > kMaxCborDepth) too_deep_ = true;
    return !too_deep_;
  }
  nlohmann::detail::json_sax_dom_parser<json> dom_;
  int depth_ = 0;
  bool too_deep_ = false;
  std::vector<std::set<std::string>> keys_;  // Keys seen in each open map.
  std::optional<std::string> duplicate_key_;
};

}  // namespace

void ParseCbor(const uint8_t* data, size_t size, const std::string& source, json* root) {
  DepthLimitedSax sax(root);
  bool ok = false;
  try {
    ok = json::sax_parse(data, data + size, &sax, json::input_format_t::cbor, /*strict=*/true);
  } catch (const json::exception& e) {
    throw Error(source + ": malformed CBOR payload: " + e.what());
  }
  if (sax.too_deep()) {
    throw Error(source + ": malformed payload: nested deeper than " +
                std::to_string(kMaxCborDepth) + " levels");
  }
  if (sax.duplicate_key()) {
    throw Error(source + ": malformed payload: a map holds the key \"" +
                ForMessage(*sax.duplicate_key()) + "\" twice");
  }
  if (!ok) throw Error(source + ": malformed CBOR payload");
}

}  // namespace aerograsp
