#include "versions.h"

#include <Eigen/Core>
#include <IpoptConfig.h>
#include <ceres/version.h>
#include <opencv2/core/version.hpp>

namespace pantilt::apps {

std::map<std::string, std::string> LibraryVersions() {
  return {{"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
                        "." + std::to_string(EIGEN_MINOR_VERSION)},
          {"ipopt", IPOPT_VERSION},
          {"ceres", CERES_VERSION_STRING},
          {"opencv", CV_VERSION}};
}

}  // namespace pantilt::apps
