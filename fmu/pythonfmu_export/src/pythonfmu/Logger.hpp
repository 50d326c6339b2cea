
#ifndef PYTHONFMU_LOGGER_HPP
#define PYTHONFMU_LOGGER_HPP

#include "fmi/fmi2Functions.h"

#include <algorithm>
#include <string>
#include <vector>

namespace pythonfmu
{

// blade-sim patch: the category of a message of the wrapper itself, by status (the categories pythonfmu declares
// in the model description), so that a host filtering categories (fmi2SetDebugLogging) still sees it.
inline const char* statusCategory(fmi2Status s)
{
    switch (s) {
        case fmi2Warning: return "logStatusWarning";
        case fmi2Discard: return "logStatusDiscard";
        case fmi2Error: return "logStatusError";
        case fmi2Fatal: return "logStatusFatal";
        default: return "logAll";
    }
}

class PyLogger
{

public:
    explicit PyLogger(std::string instanceName)
        : instanceName_(std::move(instanceName))
    { }

    void setDebugLogging(bool flag, const std::vector<std::string>& categories = {})
    {
        debugLogging_ = flag;
        categories_ = categories;
    }

    // Logs a message.
    void log(fmi2Status s, const std::string& message)
    {
        log(s, statusCategory(s), message);
    }

    void log(fmi2Status s, const std::string& category, const std::string& message)
    {
        if (debugLogging_) {
            if (categories_.empty() || std::find(categories_.begin(), categories_.end(), category) != categories_.end()) {
                // blade-sim patch: the FMI logger takes the message as a printf format (fmi2_host.c passes it to
                // vfprintf): a '%' in a file name must not become a conversion
                std::string escaped;
                escaped.reserve(message.size());
                for (char ch : message) {
                    escaped += ch;
                    if (ch == '%') escaped += '%';
                }
                debugLog(s, category, escaped);
            }
        }
    }

    virtual ~PyLogger() = default;

private:
    bool debugLogging_{false};

protected:
    std::string instanceName_;
    std::vector<std::string> categories_;

    virtual void debugLog(fmi2Status s, const std::string& category, const std::string& message) = 0;
};

} // namespace pythonfmu

#endif // PYTHONFMU_LOGGER_HPP
