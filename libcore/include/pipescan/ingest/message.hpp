#pragma once
// ROS message definitions (the .msg text a bag carries, ROS 1 or ROS 2 flavour) and a decoder
// of raw message bytes by them, for both serialisations: ROS 1 (little-endian, packed) and
// ROS 2 CDR (little-endian, aligned, 4-byte encapsulation header). Every length is checked
// against the bytes left, so a corrupt message is a DataError, never a read past its end.
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace pipescan::ingest {

enum class Encoding { Ros1, Cdr };

// One field of a message type.
struct FieldDef {
  std::string name;       // as written ("K" in ROS 1, "k" in ROS 2)
  std::string type;       // primitive ("float64", "string", "time") or the full nested type name
  bool primitive = true;
  int array = 0;          // 0: scalar; -1: sequence (length on the wire); n > 0: fixed length n
};

struct TypeDef {
  std::string name;  // "sensor_msgs/Image" (the "/msg/" of ROS 2 names removed)
  std::vector<FieldDef> fields;
};

// The types of one definition text: the top-level type and every nested one it lists.
class Schema {
 public:
  // Parses `text` (fields, constants, comments, "===...", "MSG: pkg/Type" sections) for the
  // type `type_name`. Types a field names that the text does not define are looked up among
  // the known definitions (known_types.cpp). Throws DataError(source, line, ...) on bad text
  // and on a type that is defined nowhere.
  // `enc` picks the flavour of the built-in definitions used for the missing types.
  static std::shared_ptr<const Schema> parse(const std::string& type_name, const std::string& text,
                                             const std::string& source, Encoding enc = Encoding::Cdr);
  // The built-in definition of a well-known type (sensor_msgs/Image, ...), for containers
  // that carry none (.db3 without message_definitions); nullptr when unknown.
  static std::shared_ptr<const Schema> known(const std::string& type_name, Encoding enc);

  const TypeDef& root() const { return types_.at(root_); }
  const TypeDef* find(const std::string& name) const;

 private:
  std::string root_;
  std::map<std::string, TypeDef> types_;
};

// "sensor_msgs/msg/Image" -> "sensor_msgs/Image".
std::string normalise_type(const std::string& type_name);
// The text of a built-in definition ("" when unknown); ROS 1 and ROS 2 flavours differ (Header).
std::string known_definition(const std::string& type_name, Encoding enc);

// A decoded field: a number, a text, or a run of bytes / numbers (arrays).
struct Value {
  enum class Kind { Number, Text, Bytes, Numbers } kind = Kind::Number;
  double number = 0;
  std::string text;
  const uint8_t* bytes = nullptr;  // uint8[] / char[] / byte[]: points into the message
  size_t size = 0;
  std::vector<double> numbers;
};

// Every field of a message by its lower-case path: "header.stamp.sec", "data", "k",
// "reads[2].epc". Byte arrays point into the raw bytes, which must outlive the fields.
class Fields {
 public:
  const Value* find(const std::string& path) const;
  double number(const std::string& path) const;  // throws Error when absent or not a number
  std::map<std::string, Value>& all() { return values_; }
  const std::map<std::string, Value>& all() const { return values_; }

 private:
  std::map<std::string, Value> values_;
};

// Decodes one message. `what` names it in errors ("run.bag: /left/image_raw message 12").
// Throws DataError(what, ...) on a message shorter than its type, a length past its end or
// an unknown CDR encapsulation.
Fields decode(const Schema& schema, Encoding enc, const uint8_t* data, size_t size, const std::string& what);

}  // namespace pipescan::ingest
