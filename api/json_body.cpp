#include "api/json_body.h"

#include <string>
#include <utility>
#include <vector>

#include "api/json_text.h"

namespace shiptwin::api {

using nlohmann::json;

namespace {
// Length of the longest well-formed UTF-8 prefix (RFC 3629 Table 3).
size_t ValidUtf8Prefix(std::string_view text) {
  for (size_t i = 0; i < text.size();) {
    bool valid = true;
    const size_t n = static_cast<unsigned char>(text[i]) < 0x80 ? 1 : Utf8Sequence(text, i, valid);
    if (!valid) return i;
    i += n;
  }
  return text.size();
}
}  // namespace

bool IsValidUtf8(std::string_view text) { return ValidUtf8Prefix(text) == text.size(); }

size_t Utf8Length(std::string_view text) {
  size_t count = 0;
  for (char ch : text) {
    if ((static_cast<unsigned char>(ch) & 0xC0) != 0x80) ++count;
  }
  return count;
}

namespace {

// Builds the DOM while enforcing the limits, tracking the JSON pointer of the current value so
// that errors can name it.
class LimitedDomBuilder {
 public:
  using number_integer_t = json::number_integer_t;
  using number_unsigned_t = json::number_unsigned_t;
  using number_float_t = json::number_float_t;
  using string_t = json::string_t;
  using binary_t = json::binary_t;

  explicit LimitedDomBuilder(const JsonBodyLimits& limits) : limits_(limits) {}

  bool null() { return Put(json(nullptr)); }
  bool boolean(bool v) { return Put(json(v)); }
  bool number_integer(number_integer_t v) { return Put(json(v)); }
  bool number_unsigned(number_unsigned_t v) { return Put(json(v)); }
  bool number_float(number_float_t v, const string_t&) { return Put(json(v)); }
  bool string(string_t& v) { return Put(json(std::move(v))); }
  bool binary(binary_t&) { return Fail(400, CurrentPointer(), "binary values are not JSON"); }

  bool start_object(std::size_t) { return Open(json::object()); }
  bool start_array(std::size_t) { return Open(json::array()); }
  bool end_object() { return Close(); }
  bool end_array() { return Close(); }

  bool key(string_t& k) {
    Frame& f = frames_.back();
    if (f.node->contains(k)) {
      return Fail(400, JsonPointerAppend(PointerOf(frames_.size() - 1), k),
                  "duplicate member \"" + k + "\"");
    }
    f.key = std::move(k);
    f.key_pending = true;
    return true;
  }

  bool parse_error(std::size_t position, const std::string&,
                   const nlohmann::detail::exception& ex) {
    if (error_) return false;  // our own rejection stopped the parser
    if (ex.id == 406) {        // a number beyond double's range: a value problem of that field
      return Fail(422, CurrentPointer(), "number out of the range of a double");
    }
    std::string what = ex.what();
    const size_t close = what.find("] ");
    if (close != std::string::npos) what = what.substr(close + 2);
    (void)position;
    // Inside a member's value: name the member; elsewhere the innermost container.
    const bool in_value = !frames_.empty() && frames_.back().key_pending;
    return Fail(400,
                in_value          ? CurrentPointer()
                : frames_.empty() ? ""
                                  : PointerOf(frames_.size() - 1),
                "malformed JSON: " + what);
  }

  bool failed() const { return error_; }
  Problem TakeProblem() { return std::move(problem_); }
  json TakeRoot() { return std::move(root_); }

 private:
  struct Frame {
    json* node;
    std::string key;           // member name of the value being read (objects)
    bool key_pending = false;  // a key was read and its value not yet
  };

  // Pointer of the container at frames_[depth] (from the keys / indices of the outer frames).
  std::string PointerOf(size_t depth) const {
    std::string p;
    for (size_t i = 0; i < depth; ++i) {
      const Frame& f = frames_[i];
      p = f.node->is_array() ? JsonPointerAppend(p, f.node->size() - 1)
                             : JsonPointerAppend(p, f.key);
    }
    return p;
  }
  // Pointer of the value about to be read.
  std::string CurrentPointer() const {
    if (frames_.empty()) return "";
    const Frame& f = frames_.back();
    std::string base = PointerOf(frames_.size() - 1);
    return f.node->is_array() ? JsonPointerAppend(base, f.node->size())
                              : JsonPointerAppend(base, f.key);
  }

  json* Insert(json&& v) {
    if (frames_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Frame& f = frames_.back();
    if (f.node->is_array()) {
      f.node->push_back(std::move(v));
      return &f.node->back();
    }
    f.key_pending = false;
    json& slot = (*f.node)[f.key];
    slot = std::move(v);
    return &slot;
  }

  bool Put(json&& v) {
    if (!frames_.empty() && frames_.back().node->is_array() &&
        frames_.back().node->size() >= limits_.max_array_length) {
      return Fail(400, CurrentPointer(),
                  "array longer than " + std::to_string(limits_.max_array_length) + " elements");
    }
    Insert(std::move(v));
    return true;
  }

  bool Open(json&& container) {
    if (static_cast<int>(frames_.size()) >= limits_.max_depth) {
      return Fail(400, CurrentPointer(),
                  "nesting deeper than " + std::to_string(limits_.max_depth) + " levels");
    }
    if (!frames_.empty() && frames_.back().node->is_array() &&
        frames_.back().node->size() >= limits_.max_array_length) {
      return Fail(400, CurrentPointer(),
                  "array longer than " + std::to_string(limits_.max_array_length) + " elements");
    }
    json* node = Insert(std::move(container));
    frames_.push_back({node, {}});
    return true;
  }

  bool Close() {
    frames_.pop_back();
    return true;
  }

  bool Fail(int status, std::string pointer, std::string detail) {
    error_ = true;
    std::string summary = pointer.empty() ? detail : pointer + ": " + detail;
    problem_ = MakeProblem(status, std::move(summary), {{std::move(pointer), std::move(detail)}});
    return false;
  }

  JsonBodyLimits limits_;
  json root_;
  std::vector<Frame> frames_;
  bool error_ = false;
  Problem problem_;
};

}  // namespace

Result<json> ParseJsonBody(std::string_view body, const JsonBodyLimits& limits) {
  if (body.size() > limits.max_bytes) {
    return MakeProblem(413, "request body of " + std::to_string(body.size()) +
                                " bytes exceeds the limit of " + std::to_string(limits.max_bytes) +
                                " bytes");
  }
  if (!IsValidUtf8(body)) {
    const size_t at = ValidUtf8Prefix(body);
    return MakeProblem(400, "request body is not valid UTF-8 (byte " + std::to_string(at) + ")",
                       {{"", "invalid UTF-8 at byte " + std::to_string(at)}});
  }
  try {
    LimitedDomBuilder builder(limits);
    const bool ok = json::sax_parse(body.begin(), body.end(), &builder);
    if (builder.failed()) return builder.TakeProblem();
    if (!ok) return MakeProblem(400, "malformed JSON", {{"", "malformed JSON"}});
    return builder.TakeRoot();
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("malformed JSON: ") + e.what(), {{"", "malformed JSON"}});
  }
}

}  // namespace shiptwin::api
