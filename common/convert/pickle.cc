#include "common/convert/pickle.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <unordered_map>

namespace lodge::bundle::pickle {
namespace {

// Opcodes (CPython Lib/pickletools.py).
enum Op : uint8_t {
  kMark = '(',
  kStop = '.',
  kPop = '0',
  kPopMark = '1',
  kDup = '2',
  kFloat = 'F',
  kInt = 'I',
  kBinInt = 'J',
  kBinInt1 = 'K',
  kLong = 'L',
  kBinInt2 = 'M',
  kNone = 'N',
  kPersId = 'P',
  kBinPersId = 'Q',
  kReduce = 'R',
  kString = 'S',
  kBinString = 'T',
  kShortBinString = 'U',
  kUnicode = 'V',
  kBinUnicode = 'X',
  kAppend = 'a',
  kBuild = 'b',
  kGlobal = 'c',
  kDict = 'd',
  kEmptyDict = '}',
  kAppends = 'e',
  kGet = 'g',
  kBinGet = 'h',
  kInst = 'i',
  kLongBinGet = 'j',
  kList = 'l',
  kEmptyList = ']',
  kObj = 'o',
  kPut = 'p',
  kBinPut = 'q',
  kLongBinPut = 'r',
  kSetItem = 's',
  kTuple = 't',
  kEmptyTuple = ')',
  kSetItems = 'u',
  kBinFloat = 'G',
  // protocol 2
  kProto = 0x80,
  kNewObj = 0x81,
  kExt1 = 0x82,
  kExt2 = 0x83,
  kExt4 = 0x84,
  kTuple1 = 0x85,
  kTuple2 = 0x86,
  kTuple3 = 0x87,
  kNewTrue = 0x88,
  kNewFalse = 0x89,
  kLong1 = 0x8a,
  kLong4 = 0x8b,
  // protocol 3-4 (cheap to support)
  kBinBytes = 'B',
  kShortBinBytes = 'C',
  kShortBinUnicode = 0x8c,
  kBinUnicode8 = 0x8d,
  kBinBytes8 = 0x8e,
  kStackGlobal = 0x93,
  kMemoize = 0x94,
  kFrame = 0x95,
};

constexpr uint64_t kMaxMemo = 1u << 26;  // far above any checkpoint (~20k entries)

// Owns every node of a parsed tree. Its destructor first unlinks all nodes, so neither a deeply
// nested tree (a crafted stream can nest a million tuples) nor a memo cycle (a list appended to
// itself) is a problem: no recursive destruction, no leak.
struct Document {
  std::vector<ValuePtr> nodes;
  ValuePtr root;
  ~Document() { Unlink(&nodes); }
  static void Unlink(std::vector<ValuePtr>* all) {
    for (const ValuePtr& n : *all) {
      n->items.clear();
      n->entries.clear();
      n->state.reset();
    }
  }
};

class Unpickler {
 public:
  Unpickler(const uint8_t* data, size_t size, std::string name, size_t max_values)
      : p_(data),
        end_(data + size),
        begin_(data),
        name_(std::move(name)),
        max_values_(max_values) {}
  ~Unpickler() { Document::Unlink(&nodes_); }  // empty after a successful Run()

  StatusOr<ValuePtr> Run() {
    while (true) {
      op_offset_ = static_cast<size_t>(p_ - begin_);
      uint8_t op = 0;
      LODGE_RETURN_IF_ERROR(ReadByte(&op));
      if (op == kStop) {
        if (stack_.size() != 1 || !marks_.empty()) return Error("STOP with a malformed stack");
        // The returned root shares ownership of the whole document (aliasing constructor).
        auto doc = std::make_shared<Document>();
        doc->root = stack_.back();
        doc->nodes = std::move(nodes_);
        nodes_.clear();
        Value* root = doc->root.get();
        return ValuePtr(std::move(doc), root);
      }
      LODGE_RETURN_IF_ERROR(Step(op));
      if (nodes_.size() > max_values_) return Error("too many objects (not a checkpoint?)");
    }
  }

 private:
  Status Error(const std::string& what) const {
    return DataLossError(name_ + ": pickle byte " + std::to_string(op_offset_) + ": " + what);
  }

  Status Need(size_t n) const {
    if (static_cast<size_t>(end_ - p_) < n) return Error("truncated pickle stream");
    return OkStatus();
  }
  Status ReadByte(uint8_t* b) {
    LODGE_RETURN_IF_ERROR(Need(1));
    *b = *p_++;
    return OkStatus();
  }
  Status ReadLE(size_t n, uint64_t* v) {
    LODGE_RETURN_IF_ERROR(Need(n));
    *v = 0;
    for (size_t i = 0; i < n; ++i) *v |= static_cast<uint64_t>(p_[i]) << (8 * i);
    p_ += n;
    return OkStatus();
  }
  Status ReadBytes(uint64_t n, std::string* out) {
    if (n > static_cast<uint64_t>(end_ - p_)) return Error("truncated pickle stream");
    out->assign(reinterpret_cast<const char*>(p_), static_cast<size_t>(n));
    p_ += n;
    return OkStatus();
  }
  Status ReadLine(std::string* out) {
    const uint8_t* nl = static_cast<const uint8_t*>(std::memchr(p_, '\n', end_ - p_));
    if (!nl) return Error("truncated pickle stream (no end of line)");
    out->assign(reinterpret_cast<const char*>(p_), nl - p_);
    p_ = nl + 1;
    return OkStatus();
  }

  Status Pop(ValuePtr* v) {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) {
      return Error("stack underflow");
    }
    *v = std::move(stack_.back());
    stack_.pop_back();
    return OkStatus();
  }
  Status Top(ValuePtr* v) {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) {
      return Error("stack underflow");
    }
    *v = stack_.back();
    return OkStatus();
  }
  // Pops everything above the last MARK, and the mark.
  Status PopMark(std::vector<ValuePtr>* items) {
    if (marks_.empty()) return Error("no MARK on the stack");
    const size_t m = marks_.back();
    marks_.pop_back();
    items->assign(std::make_move_iterator(stack_.begin() + static_cast<long>(m)),
                  std::make_move_iterator(stack_.end()));
    stack_.resize(m);
    return OkStatus();
  }
  ValuePtr Make(Kind kind) {
    auto v = std::make_shared<Value>();
    v->kind = kind;
    nodes_.push_back(v);
    return v;
  }
  void Push(ValuePtr v) { stack_.push_back(std::move(v)); }
  void PushInt(int64_t i) {
    auto v = Make(Kind::kInt);
    v->int_value = i;
    Push(std::move(v));
  }
  void PushString(Kind kind, std::string s) {
    auto v = Make(kind);
    v->text = std::move(s);
    Push(std::move(v));
  }
  ValuePtr Tuple(std::vector<ValuePtr> items) {
    auto v = Make(Kind::kTuple);
    v->items = std::move(items);
    return v;
  }

  Status Memo(uint64_t index) {
    if (index >= kMaxMemo) return Error("memo index too large");
    ValuePtr v;
    LODGE_RETURN_IF_ERROR(Top(&v));
    memo_[index] = std::move(v);
    return OkStatus();
  }
  Status Get(uint64_t index) {
    const auto it = memo_.find(index);
    if (it == memo_.end()) return Error("memo index " + std::to_string(index) + " not set");
    Push(it->second);
    return OkStatus();
  }

  Status SetItems(const std::vector<ValuePtr>& kv) {
    if (kv.size() % 2 != 0) return Error("SETITEMS with an odd number of items");
    ValuePtr d;
    LODGE_RETURN_IF_ERROR(Top(&d));
    if (!d || (d->kind != Kind::kDict && d->kind != Kind::kObject)) {
      return Error("SETITEM on a " + (d ? d->Describe() : std::string("null")));
    }
    for (size_t i = 0; i < kv.size(); i += 2) d->entries.emplace_back(kv[i], kv[i + 1]);
    return OkStatus();
  }
  Status Appends(const std::vector<ValuePtr>& items) {
    ValuePtr l;
    LODGE_RETURN_IF_ERROR(Top(&l));
    if (!l || l->kind != Kind::kList) {
      return Error("APPEND on a " + (l ? l->Describe() : std::string("null")));
    }
    l->items.insert(l->items.end(), items.begin(), items.end());
    return OkStatus();
  }

  static bool IsIntTuple(const Value& v, std::vector<int64_t>* out) {
    if (v.kind != Kind::kTuple) return false;
    out->clear();
    for (const auto& e : v.items) {
      if (e->kind != Kind::kInt) return false;
      out->push_back(e->int_value);
    }
    return true;
  }

  // The only callables with a meaning; everything else becomes an inert object.
  StatusOr<ValuePtr> Reduce(const ValuePtr& callable, const ValuePtr& args) {
    if (callable->kind != Kind::kGlobal) return Error("REDUCE of a " + callable->Describe());
    if (args->kind != Kind::kTuple) return Error("REDUCE arguments are not a tuple");
    const std::string& fn = callable->text;
    const auto& a = args->items;
    if (fn == "collections.OrderedDict") {
      if (!a.empty()) return Error("OrderedDict with constructor arguments");
      return Make(Kind::kDict);
    }
    if (fn == "torch._utils._rebuild_tensor_v2") {
      if (a.size() < 4 || a[0]->kind != Kind::kStorage || a[1]->kind != Kind::kInt) {
        return Error("malformed _rebuild_tensor_v2 arguments");
      }
      auto t = Make(Kind::kTensor);
      t->tensor.storage = a[0]->storage;
      t->tensor.storage_offset = a[1]->int_value;
      if (!IsIntTuple(*a[2], &t->tensor.size) || !IsIntTuple(*a[3], &t->tensor.stride) ||
          t->tensor.size.size() != t->tensor.stride.size()) {
        return Error("malformed tensor size/stride in _rebuild_tensor_v2");
      }
      return t;
    }
    if (fn == "torch._utils._rebuild_parameter" ||
        fn == "torch._utils._rebuild_parameter_with_state") {
      if (a.empty() || a[0]->kind != Kind::kTensor) return Error("malformed _rebuild_parameter");
      return a[0];
    }
    if (fn == "_codecs.encode") {  // protocol-2 bytes: encode(str, 'latin1')
      if (a.size() != 2 || a[0]->kind != Kind::kString || !a[1]->is_str("latin1")) {
        return Error("unsupported _codecs.encode call");
      }
      std::string out;
      const std::string& s = a[0]->text;
      for (size_t i = 0; i < s.size(); ++i) {  // UTF-8 code points < 256 -> one byte each
        const auto c = static_cast<uint8_t>(s[i]);
        if (c < 0x80) {
          out.push_back(static_cast<char>(c));
        } else if ((c & 0xE0) == 0xC0 && i + 1 < s.size() && c <= 0xC3) {
          out.push_back(static_cast<char>(((c & 0x1F) << 6) | (s[++i] & 0x3F)));
        } else {
          return Error("bytes literal outside latin-1");
        }
      }
      auto v = Make(Kind::kBytes);
      v->text = std::move(out);
      return v;
    }
    auto obj = Make(Kind::kObject);
    obj->text = fn;
    obj->items = a;
    return obj;
  }

  StatusOr<ValuePtr> PersistentLoad(const ValuePtr& pid) {
    const auto& a = pid->items;
    if (pid->kind != Kind::kTuple || a.size() != 5 || !a[0]->is_str("storage") ||
        a[1]->kind != Kind::kGlobal || a[2]->kind != Kind::kString || a[3]->kind != Kind::kString ||
        a[4]->kind != Kind::kInt || a[4]->int_value < 0) {
      return Error("persistent id is not a torch storage ('storage', type, key, location, numel)");
    }
    const std::string& type = a[1]->text;
    if (type.rfind("torch.", 0) != 0) return Error("storage type " + type + " is not a torch type");
    auto ref = std::make_shared<StorageRef>();
    ref->type = type.substr(6);
    ref->key = a[2]->text;
    ref->location = a[3]->text;
    ref->numel = a[4]->int_value;
    auto v = Make(Kind::kStorage);
    v->storage = std::move(ref);
    return v;
  }

  Status PushLong(const std::string& bytes) {
    if (bytes.size() > 8) return Error("integer wider than 64 bits");
    uint64_t u = 0;
    for (size_t i = 0; i < bytes.size(); ++i)
      u |= static_cast<uint64_t>(static_cast<uint8_t>(bytes[i])) << (8 * i);
    if (!bytes.empty() && bytes.size() < 8 && (static_cast<uint8_t>(bytes.back()) & 0x80)) {
      u |= ~uint64_t{0} << (8 * bytes.size());  // sign-extend
    }
    PushInt(static_cast<int64_t>(u));
    return OkStatus();
  }

  Status Step(uint8_t op) {
    uint64_t n = 0;
    std::string s;
    ValuePtr a, b, c;
    std::vector<ValuePtr> items;
    switch (op) {
      case kProto:
        return ReadLE(1, &n);
      case kFrame:
        return ReadLE(8, &n);
      case kMark:
        marks_.push_back(stack_.size());
        return OkStatus();
      case kPop:
        return Pop(&a);
      case kPopMark:
        return PopMark(&items);
      case kDup:
        LODGE_RETURN_IF_ERROR(Top(&a));
        Push(a);
        return OkStatus();
      case kNone:
        Push(Make(Kind::kNone));
        return OkStatus();
      case kNewTrue:
      case kNewFalse: {
        auto v = Make(Kind::kBool);
        v->bool_value = op == kNewTrue;
        Push(std::move(v));
        return OkStatus();
      }
      case kBinInt:
        LODGE_RETURN_IF_ERROR(ReadLE(4, &n));
        PushInt(static_cast<int32_t>(static_cast<uint32_t>(n)));
        return OkStatus();
      case kBinInt1:
        LODGE_RETURN_IF_ERROR(ReadLE(1, &n));
        PushInt(static_cast<int64_t>(n));
        return OkStatus();
      case kBinInt2:
        LODGE_RETURN_IF_ERROR(ReadLE(2, &n));
        PushInt(static_cast<int64_t>(n));
        return OkStatus();
      case kLong1:
        LODGE_RETURN_IF_ERROR(ReadLE(1, &n));
        LODGE_RETURN_IF_ERROR(ReadBytes(n, &s));
        return PushLong(s);
      case kLong4:
        LODGE_RETURN_IF_ERROR(ReadLE(4, &n));
        LODGE_RETURN_IF_ERROR(ReadBytes(n, &s));
        return PushLong(s);
      case kInt:
      case kLong: {
        LODGE_RETURN_IF_ERROR(ReadLine(&s));
        if (op == kInt && (s == "00" || s == "01")) {
          auto v = Make(Kind::kBool);
          v->bool_value = s == "01";
          Push(std::move(v));
          return OkStatus();
        }
        if (!s.empty() && s.back() == 'L') s.pop_back();
        char* endp = nullptr;
        errno = 0;
        const long long v = std::strtoll(s.c_str(), &endp, 10);
        if (s.empty() || *endp != '\0' || errno == ERANGE) return Error("bad integer literal");
        PushInt(v);
        return OkStatus();
      }
      case kBinFloat: {
        LODGE_RETURN_IF_ERROR(Need(8));
        uint64_t bits = 0;
        for (int i = 0; i < 8; ++i) bits = (bits << 8) | p_[i];  // big-endian
        p_ += 8;
        auto v = Make(Kind::kFloat);
        std::memcpy(&v->float_value, &bits, 8);
        Push(std::move(v));
        return OkStatus();
      }
      case kFloat: {
        LODGE_RETURN_IF_ERROR(ReadLine(&s));
        char* endp = nullptr;
        auto v = Make(Kind::kFloat);
        v->float_value = std::strtod(s.c_str(), &endp);
        if (s.empty() || *endp != '\0') return Error("bad float literal");
        Push(std::move(v));
        return OkStatus();
      }
      case kBinUnicode:
      case kBinString:
        LODGE_RETURN_IF_ERROR(ReadLE(4, &n));
        if (op == kBinString && (n & 0x80000000u)) return Error("negative string length");
        LODGE_RETURN_IF_ERROR(ReadBytes(n, &s));
        PushString(Kind::kString, std::move(s));
        return OkStatus();
      case kShortBinUnicode:
      case kShortBinString:
        LODGE_RETURN_IF_ERROR(ReadLE(1, &n));
        LODGE_RETURN_IF_ERROR(ReadBytes(n, &s));
        PushString(Kind::kString, std::move(s));
        return OkStatus();
      case kBinUnicode8:
        LODGE_RETURN_IF_ERROR(ReadLE(8, &n));
        LODGE_RETURN_IF_ERROR(ReadBytes(n, &s));
        PushString(Kind::kString, std::move(s));
        return OkStatus();
      case kBinBytes:
      case kShortBinBytes:
      case kBinBytes8:
        LODGE_RETURN_IF_ERROR(ReadLE(op == kShortBinBytes ? 1 : op == kBinBytes ? 4 : 8, &n));
        LODGE_RETURN_IF_ERROR(ReadBytes(n, &s));
        PushString(Kind::kBytes, std::move(s));
        return OkStatus();
      case kEmptyTuple:
        Push(Tuple({}));
        return OkStatus();
      case kTuple1:
      case kTuple2:
      case kTuple3: {
        const size_t k = op - kTuple1 + 1;
        items.resize(k);
        for (size_t i = k; i-- > 0;) LODGE_RETURN_IF_ERROR(Pop(&items[i]));
        Push(Tuple(std::move(items)));
        return OkStatus();
      }
      case kTuple:
        LODGE_RETURN_IF_ERROR(PopMark(&items));
        Push(Tuple(std::move(items)));
        return OkStatus();
      case kEmptyList:
        Push(Make(Kind::kList));
        return OkStatus();
      case kList: {
        LODGE_RETURN_IF_ERROR(PopMark(&items));
        auto v = Make(Kind::kList);
        v->items = std::move(items);
        Push(std::move(v));
        return OkStatus();
      }
      case kEmptyDict:
        Push(Make(Kind::kDict));
        return OkStatus();
      case kDict: {
        LODGE_RETURN_IF_ERROR(PopMark(&items));
        Push(Make(Kind::kDict));
        return SetItems(items);
      }
      case kAppend:
        LODGE_RETURN_IF_ERROR(Pop(&a));
        return Appends({a});
      case kAppends:
        LODGE_RETURN_IF_ERROR(PopMark(&items));
        return Appends(items);
      case kSetItem:
        LODGE_RETURN_IF_ERROR(Pop(&b));
        LODGE_RETURN_IF_ERROR(Pop(&a));
        return SetItems({a, b});
      case kSetItems:
        LODGE_RETURN_IF_ERROR(PopMark(&items));
        return SetItems(items);
      case kBinPut:
        LODGE_RETURN_IF_ERROR(ReadLE(1, &n));
        return Memo(n);
      case kLongBinPut:
        LODGE_RETURN_IF_ERROR(ReadLE(4, &n));
        return Memo(n);
      case kMemoize:
        return Memo(memo_.size());
      case kPut: {
        LODGE_RETURN_IF_ERROR(ReadLine(&s));
        char* endp = nullptr;
        const unsigned long long i = std::strtoull(s.c_str(), &endp, 10);
        if (s.empty() || *endp != '\0') return Error("bad PUT index");
        return Memo(i);
      }
      case kBinGet:
        LODGE_RETURN_IF_ERROR(ReadLE(1, &n));
        return Get(n);
      case kLongBinGet:
        LODGE_RETURN_IF_ERROR(ReadLE(4, &n));
        return Get(n);
      case kGet: {
        LODGE_RETURN_IF_ERROR(ReadLine(&s));
        char* endp = nullptr;
        const unsigned long long i = std::strtoull(s.c_str(), &endp, 10);
        if (s.empty() || *endp != '\0') return Error("bad GET index");
        return Get(i);
      }
      case kGlobal: {
        std::string module, name;
        LODGE_RETURN_IF_ERROR(ReadLine(&module));
        LODGE_RETURN_IF_ERROR(ReadLine(&name));
        PushString(Kind::kGlobal, module + "." + name);
        return OkStatus();
      }
      case kStackGlobal:
        LODGE_RETURN_IF_ERROR(Pop(&b));
        LODGE_RETURN_IF_ERROR(Pop(&a));
        if (a->kind != Kind::kString || b->kind != Kind::kString) {
          return Error("STACK_GLOBAL of non-strings");
        }
        PushString(Kind::kGlobal, a->text + "." + b->text);
        return OkStatus();
      case kReduce: {
        LODGE_RETURN_IF_ERROR(Pop(&b));
        LODGE_RETURN_IF_ERROR(Pop(&a));
        LODGE_ASSIGN_OR_RETURN(ValuePtr v, Reduce(a, b));
        Push(std::move(v));
        return OkStatus();
      }
      case kNewObj: {
        LODGE_RETURN_IF_ERROR(Pop(&b));
        LODGE_RETURN_IF_ERROR(Pop(&a));
        if (a->kind != Kind::kGlobal || b->kind != Kind::kTuple) return Error("malformed NEWOBJ");
        auto obj = Make(Kind::kObject);
        obj->text = a->text;
        obj->items = b->items;
        Push(std::move(obj));
        return OkStatus();
      }
      case kBuild:
        LODGE_RETURN_IF_ERROR(Pop(&b));
        LODGE_RETURN_IF_ERROR(Top(&a));
        if (a->kind != Kind::kObject && a->kind != Kind::kDict && a->kind != Kind::kTensor) {
          return Error("BUILD on a " + a->Describe());
        }
        a->state = std::move(b);
        return OkStatus();
      case kBinPersId: {
        LODGE_RETURN_IF_ERROR(Pop(&a));
        LODGE_ASSIGN_OR_RETURN(ValuePtr v, PersistentLoad(a));
        Push(std::move(v));
        return OkStatus();
      }
      default: {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", op);
        return Error(std::string("unsupported pickle opcode ") + hex +
                     " (not a torch.save checkpoint, or corrupted)");
      }
    }
  }

  const uint8_t* p_;
  const uint8_t* end_;
  const uint8_t* begin_;
  std::string name_;
  size_t max_values_;
  size_t op_offset_ = 0;
  std::vector<ValuePtr> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, ValuePtr> memo_;
  std::vector<ValuePtr> nodes_;  // every node made, for Document
};

}  // namespace

const Value* Value::Find(const std::string& key) const {
  if (kind != Kind::kDict && kind != Kind::kObject) return nullptr;
  for (const auto& [k, v] : entries) {
    if (k->is_str(key)) return v.get();
  }
  return nullptr;
}

const Value* Value::Attribute(const std::string& key) const {
  if (!state) return nullptr;
  if (const Value* v = state->Find(key)) return v;
  // (state, slotstate) tuples: look in the first element.
  if (state->kind == Kind::kTuple && !state->items.empty()) return state->items[0]->Find(key);
  return nullptr;
}

std::string Value::Describe() const {
  switch (kind) {
    case Kind::kNone:
      return "None";
    case Kind::kBool:
      return "bool";
    case Kind::kInt:
      return "int";
    case Kind::kFloat:
      return "float";
    case Kind::kString:
      return "str";
    case Kind::kBytes:
      return "bytes";
    case Kind::kTuple:
      return "tuple";
    case Kind::kList:
      return "list";
    case Kind::kDict:
      return "dict";
    case Kind::kGlobal:
      return "global " + text;
    case Kind::kObject:
      return "object " + text;
    case Kind::kTensor:
      return "tensor";
    case Kind::kStorage:
      return "storage";
  }
  return "value";
}

StatusOr<ValuePtr> Unpickle(const uint8_t* data, size_t size, const std::string& name,
                            size_t max_values) {
  if (size == 0) return DataLossError(name + ": empty pickle stream");
  return Unpickler(data, size, name, max_values).Run();
}

}  // namespace lodge::bundle::pickle
