// shiptwin-openapi [OUT]: writes the OpenAPI document of shiptwin's API (api/openapi.h) to OUT
// or stdout. Used by the lint test and to publish the document without running the server.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "api/openapi.h"

int main(int argc, char** argv) {
  const std::string doc = shiptwin::api::OpenApiJson();
  if (argc > 2 || (argc == 2 && std::string(argv[1]).starts_with("-"))) {
    std::cerr << "usage: shiptwin-openapi [OUT.json]\n";
    return 2;
  }
  if (argc == 2) {
    std::ofstream out(argv[1], std::ios::binary);
    out << doc << '\n';
    if (!out) {
      std::cerr << "shiptwin-openapi: cannot write " << argv[1] << '\n';
      return 1;
    }
    return 0;
  }
  std::cout << doc << '\n';
  return std::cout ? 0 : 1;
}
