#include "common/convert/yaml_config.h"

#include <yaml.h>

#include <cerrno>
#include <cstdlib>
#include <memory>

#include "common/base/file_util.h"

namespace lodge::bundle {
namespace {

std::string Dotted(const std::vector<std::string>& keys) {
  std::string s;
  for (const auto& k : keys) s += (s.empty() ? "" : ".") + k;
  return s;
}

yaml_node_t* MappingValue(yaml_document_t* doc, yaml_node_t* node, const std::string& key) {
  if (!node || node->type != YAML_MAPPING_NODE) return nullptr;
  for (yaml_node_pair_t* pair = node->data.mapping.pairs.start; pair < node->data.mapping.pairs.top;
       ++pair) {
    yaml_node_t* k = yaml_document_get_node(doc, pair->key);
    if (k && k->type == YAML_SCALAR_NODE &&
        std::string(reinterpret_cast<const char*>(k->data.scalar.value), k->data.scalar.length) ==
            key) {
      return yaml_document_get_node(doc, pair->value);
    }
  }
  return nullptr;
}

}  // namespace

StatusOr<int> ReadYamlInt(const std::string& path, const std::vector<std::string>& keys) {
  LODGE_ASSIGN_OR_RETURN(std::string text, ReadFileString(path));
  yaml_parser_t parser;
  if (!yaml_parser_initialize(&parser)) return InternalError("libyaml: cannot initialise");
  std::unique_ptr<yaml_parser_t, void (*)(yaml_parser_t*)> parser_guard(&parser,
                                                                        yaml_parser_delete);
  yaml_parser_set_input_string(&parser, reinterpret_cast<const unsigned char*>(text.data()),
                               text.size());
  yaml_document_t doc;
  if (!yaml_parser_load(&parser, &doc)) {
    return DataLossError(path + ": not valid yaml (" +
                         std::string(parser.problem ? parser.problem : "parse error") +
                         " at line " + std::to_string(parser.problem_mark.line + 1) + ")");
  }
  std::unique_ptr<yaml_document_t, void (*)(yaml_document_t*)> doc_guard(&doc,
                                                                         yaml_document_delete);
  yaml_node_t* node = yaml_document_get_root_node(&doc);
  for (const std::string& k : keys) node = MappingValue(&doc, node, k);
  if (!node) return NotFoundError(path + ": no " + Dotted(keys));
  if (node->type != YAML_SCALAR_NODE) {
    return InvalidArgumentError(path + ": " + Dotted(keys) + " is not a scalar");
  }
  const std::string value(reinterpret_cast<const char*>(node->data.scalar.value),
                          node->data.scalar.length);
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(value.c_str(), &end, 10);
  if (value.empty() || *end != '\0' || errno == ERANGE || v < 0 || v > (1 << 20)) {
    return InvalidArgumentError(path + ": " + Dotted(keys) + " = '" + value +
                                "' is not an integer");
  }
  return static_cast<int>(v);
}

}  // namespace lodge::bundle
