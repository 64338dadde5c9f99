#include "app.hpp"

#include <exception>
#include <iostream>

#include "svnav/error.hpp"

namespace svnav::app {

int run(CLI::App& cli, int argc, char** argv, const std::function<int()>& body) {
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return cli.exit(e);
  }
  try {
    return body();
  } catch (const svnav::Error& e) {
    std::cerr << cli.get_name() << ": error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << cli.get_name() << ": internal error: " << e.what() << '\n';
    return 1;
  }
}

int not_implemented(const std::string& tool, const std::string& what) {
  std::cerr << tool << ": " << what << " is not implemented yet\n";
  return kNotImplemented;
}

}  // namespace svnav::app
