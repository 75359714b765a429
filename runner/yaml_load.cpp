#include "runner/yaml_load.h"

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fmt/format.h>
#include <map>
#include <sstream>
#include <vector>

namespace cyclo {

namespace {

// The size (nodes) and height (levels of lists and maps: 0 for a scalar) of a node, aliases
// counted as the node they name.
struct Shape {
  long long size = 1;
  int height = 0;
};

class BoundsCheck : public YAML::EventHandler {
 public:
  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t anchor) override { add({}, anchor); }
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t anchor,
                const std::string&) override {
    add({}, anchor);
  }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    for (const Open& o : open_)
      if (o.anchor == anchor)
        throw YamlLimitError(mark, "an alias inside the node it names: the value would contain "
                                   "itself without end");
    const auto it = done_.find(anchor);
    const Shape s = it == done_.end() ? Shape{} : it->second;
    if (depth() + s.height > kMaxYamlDepth)
      throw YamlLimitError(mark, fmt::format("this alias nests the file deeper than {} levels "
                                             "of lists and maps",
                                             kMaxYamlDepth));
    alias_nodes_ += s.size;
    if (alias_nodes_ > kMaxAliasNodes)
      throw YamlLimitError(
          mark, fmt::format("the file's aliases stand for more than {} values, lists and maps "
                            "in all (this one for {}); write the values out or use fewer "
                            "aliases",
                            kMaxAliasNodes, s.size));
    add(s, YAML::NullAnchor);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                       YAML::EmitterStyle::value) override {
    start(mark, anchor);
  }
  void OnSequenceEnd() override { end(); }
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                  YAML::EmitterStyle::value) override {
    start(mark, anchor);
  }
  void OnMapEnd() override { end(); }

 private:
  struct Open {
    YAML::anchor_t anchor;
    Shape shape;
  };

  int depth() const { return static_cast<int>(open_.size()); }

  void start(const YAML::Mark& mark, YAML::anchor_t anchor) {
    if (depth() + 1 > kMaxYamlDepth)
      throw YamlLimitError(mark, fmt::format("lists and maps nested deeper than {} levels",
                                             kMaxYamlDepth));
    open_.push_back({anchor, Shape{1, 1}});
  }
  void end() {
    const Open o = open_.back();
    open_.pop_back();
    add(o.shape, o.anchor);
  }
  // A finished node: remembered by its anchor, counted in its parent.
  void add(const Shape& s, YAML::anchor_t anchor) {
    if (anchor != YAML::NullAnchor) done_[anchor] = s;
    if (open_.empty()) return;
    Shape& parent = open_.back().shape;
    parent.size += s.size;
    parent.height = std::max(parent.height, s.height + 1);
  }

  std::vector<Open> open_;
  std::map<YAML::anchor_t, Shape> done_;
  long long alias_nodes_ = 0;
};

}  // namespace

YAML::Node load_yaml(const std::string& text) {
  std::istringstream in(text);
  YAML::Parser parser(in);
  BoundsCheck check;
  parser.HandleNextDocument(check);
  return YAML::Load(text);
}

std::string yaml_problem(const YAML::Exception& e) {
  if (dynamic_cast<const YamlLimitError*>(&e)) return e.msg;
  return "not valid YAML: " + e.msg;
}

}  // namespace cyclo
