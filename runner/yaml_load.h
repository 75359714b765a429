// YAML text into a node tree, bounded. yaml-cpp shares an aliased node rather than copying
// it, but every walk over the tree (a study's duplicate-key check, a case's keys) visits it
// once per alias: ten nested levels of ten aliases are 10^10 visits from 600 bytes, and an
// alias inside the node it names is a cycle no walk leaves. So the text is first read as
// yaml-cpp's event stream, counting each alias as the size and depth of the node it names.
#pragma once

#include <yaml-cpp/exceptions.h>
#include <yaml-cpp/node/node.h>

#include <string>

namespace cyclo {

constexpr int kMaxYamlDepth = 100;               // nested lists and maps, aliases expanded
constexpr long long kMaxAliasNodes = 1'000'000;  // nodes that aliases stand for, in all

// Valid YAML that cyclo refuses to read (too deep, too many nodes through aliases, an
// alias inside its own node); its msg is a plain sentence, its mark where it was found.
struct YamlLimitError : YAML::ParserException {
  using YAML::ParserException::ParserException;
};

// The first document of `text`. Throws YAML::ParserException (a YamlLimitError for text
// beyond the bounds above).
YAML::Node load_yaml(const std::string& text);

// What is wrong with the text, for a message after "FILE:LINE:COL: ": "not valid YAML:
// ..." or the bound it breaks.
std::string yaml_problem(const YAML::Exception& e);

}  // namespace cyclo
