#pragma once
#include <string>

namespace posebench::pipelines {

// "posebench X.Y.Z" and the versions of the libraries this binary was built with, one per line.
std::string VersionText();

}  // namespace posebench::pipelines
