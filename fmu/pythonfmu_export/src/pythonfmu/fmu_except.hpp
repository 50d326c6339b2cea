
#ifndef PYTHONFMU_FMU_EXCEPT_HPP
#define PYTHONFMU_FMU_EXCEPT_HPP

#include "fmi/fmi2Functions.h"

#include <stdexcept>
#include <string>

namespace pythonfmu {

    // The instance cannot be created or is lost (fmi2Instantiate returns NULL / fmi2Fatal).
    class fatal_error final : public std::runtime_error {
    public:
        explicit fatal_error(const std::string &msg) : std::runtime_error(msg) {}
    };

    // blade-sim patch: a call that failed with a status (fmi2Discard or fmi2Error) and a message; the instance
    // lives on (a Python exception in the slave, a bad argument of the host).
    class status_error final : public std::runtime_error {
    public:
        status_error(fmi2Status s, const std::string &msg) : std::runtime_error(msg), status(s) {}
        fmi2Status status;
    };


}// namespace pythonfmu

#endif//PYTHONFMU_FMU_EXCEPT_HPP
