// Locating the public datasets under LOWVIS_DATA (default: ../shared/data).
#pragma once

#include <optional>
#include <string>

namespace lowvis {

// The dataset root: $LOWVIS_DATA if set and non-empty, else the build-time
// default (<repository>/../shared/data).
std::string DataRoot();

// DataRoot()/name if that directory exists, else std::nullopt.
std::optional<std::string> FindDataset(const std::string& name);

// (root_override or DataRoot())/name if that directory exists; otherwise throws
// IoError naming the missing path and telling the user to set LOWVIS_DATA.
std::string RequireDataset(const std::string& name, const std::string& root_override = "");

}  // namespace lowvis
