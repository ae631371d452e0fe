#include "api/version.h"

#include "api/views.h"

#ifndef SHIPTWIN_VERSION
#define SHIPTWIN_VERSION "0.0.0"
#endif
#ifndef SHIPTWIN_BUILD_TYPE
#define SHIPTWIN_BUILD_TYPE ""
#endif

namespace shiptwin::api {

nlohmann::json VersionJson() {
  return {{"version", SHIPTWIN_VERSION},
          {"api_version", kApiVersion},
          {"schema_version", kSchemaVersion},
          {"build", {{"compiler", __VERSION__}, {"type", SHIPTWIN_BUILD_TYPE}}}};
}

}  // namespace shiptwin::api
