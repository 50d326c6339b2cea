
#include "Logger.hpp"
#include "SlaveInstance.hpp"
#include "fmi/fmi2Functions.h"
#include "fmu_except.hpp"

#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <unordered_set>
#include <vector>

namespace
{

class Fmi2Logger : public pythonfmu::PyLogger
{

public:
    explicit Fmi2Logger(const std::string& instanceName, const fmi2CallbackFunctions* f)
        : PyLogger(instanceName)
        , f_(f)
    { }

protected:
    void debugLog(fmi2Status s, const std::string& category, const std::string& message) override
    {
        if (f_ == nullptr || f_->logger == nullptr) return; // blade-sim patch: no logger, no message
        f_->logger(f_->componentEnvironment, instanceName_.c_str(),
            s, category.empty() ? nullptr : category.c_str(), message.c_str());
    }

private:
    const fmi2CallbackFunctions* f_;
};

// A struct that holds all the data for one model instance.
struct Fmi2Component
{

    Fmi2Component(std::unique_ptr<pythonfmu::SlaveInstance> slave, std::unique_ptr<Fmi2Logger> logger)
        : logger(std::move(logger))
        , slave(std::move(slave))
    { }

    double lastSuccessfulTime{0};
    bool wantsToTerminate{false};

    // blade-sim patch: the logger is declared first, so that it outlives the slave (members are destroyed in
    // reverse order; upstream destroyed the logger first and the slave's destructor then logged through it)
    std::unique_ptr<Fmi2Logger> logger;
    std::unique_ptr<pythonfmu::SlaveInstance> slave;
};

// blade-sim patch: the live instances. Every entry point looks its component up here and returns fmi2Error for
// anything else (NULL, a freed instance, a second fmi2FreeInstance), instead of dereferencing it.
std::mutex liveMutex;
std::unordered_set<const void*>& live()
{
    static auto* set = new std::unordered_set<const void*>(); // never destroyed: usable in exit handlers
    return *set;
}

Fmi2Component* lookup(fmi2Component c)
{
    const auto lock = std::lock_guard{liveMutex};
    return live().count(c) != 0 ? static_cast<Fmi2Component*>(c) : nullptr;
}

// One FMI call on a live component: the slave's status, or the status and message of what it threw.
template<class F>
fmi2Status guarded(fmi2Component c, const char* what, F&& f)
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    try {
        return f(*component);
    } catch (const pythonfmu::status_error& e) {
        component->logger->log(e.status, e.what());
        return e.status;
    } catch (const pythonfmu::fatal_error& e) {
        component->logger->log(fmi2Fatal, e.what());
        return fmi2Fatal;
    } catch (const std::exception& e) {
        component->logger->log(fmi2Error, std::string(what) + ": " + e.what());
        return fmi2Error;
    }
}

} // namespace


// FMI functions
extern "C" {

// =============================================================================
// FMI 2.0 functions
// =============================================================================


const char* fmi2GetTypesPlatform()
{
    return fmi2TypesPlatform;
}


const char* fmi2GetVersion()
{
    return "2.0";
}


fmi2Component fmi2Instantiate(fmi2String instanceName,
    fmi2Type fmuType,
    fmi2String fmuGUID,
    fmi2String fmuResourceLocation,
    const fmi2CallbackFunctions* functions,
    fmi2Boolean visible,
    fmi2Boolean loggingOn)
{
    // blade-sim patch: the arguments checked (upstream dereferenced NULL ones), co-simulation only
    auto logger = std::make_unique<Fmi2Logger>(instanceName != nullptr ? instanceName : "", functions);
    logger->setDebugLogging(loggingOn);
    if (instanceName == nullptr || fmuResourceLocation == nullptr || functions == nullptr) {
        logger->log(fmi2Error, "fmi2Instantiate: instanceName, fmuResourceLocation and functions must not be NULL");
        return nullptr;
    }
    if (fmuType != fmi2CoSimulation) {
        logger->log(fmi2Error, "fmi2Instantiate: this FMU is for co-simulation only (fmuType = fmi2CoSimulation)");
        return nullptr;
    }

    // Convert URI %20 to space
    auto resources = std::regex_replace(std::string(fmuResourceLocation), std::regex("%20"), " ");
    const auto find = resources.find("file://");

    if (find != std::string::npos) {
#ifdef _MSC_VER
        resources.replace(find, 8, "");
#else
        resources.replace(find, 7, "");
#endif
    }

    try {

        auto instance = pythonfmu::createInstance(
            {logger.get(),
                visible == fmi2True,
                instanceName,
                resources,
                nullptr});

        auto component = std::make_unique<Fmi2Component>(std::move(instance), std::move(logger));
        const auto lock = std::lock_guard{liveMutex};
        live().insert(component.get());
        return component.release();
    } catch (const std::exception& e) {
        logger->log(fmi2Fatal, e.what());
        return nullptr;
    }
}


void fmi2FreeInstance(fmi2Component c)
{
    {
        const auto lock = std::lock_guard{liveMutex};
        if (live().erase(c) == 0) return; // NULL, unknown or already freed: nothing to do
    }
    delete static_cast<Fmi2Component*>(c);
}


fmi2Status fmi2SetDebugLogging(
    fmi2Component c,
    fmi2Boolean loggingOn,
    size_t nCategories,
    const fmi2String categories[])
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    if (nCategories > 0 && categories == nullptr) {
        component->logger->log(fmi2Error, "fmi2SetDebugLogging: categories is NULL with nCategories > 0");
        return fmi2Error;
    }

    std::vector<std::string> categoriesVec;
    if (nCategories > 0) {
        // Convert categories to std::vector<std::string>
        categoriesVec.reserve(nCategories);
        for (size_t i = 0; i < nCategories; ++i) {
            if (categories[i] != nullptr) categoriesVec.emplace_back(categories[i]);
        }
    }

    component->logger->setDebugLogging(loggingOn, categoriesVec);

    return fmi2OK;
}


fmi2Status fmi2SetupExperiment(
    fmi2Component c,
    fmi2Boolean toleranceDefined,
    fmi2Real tolerance,
    fmi2Real startTime,
    fmi2Boolean stopTimeDefined,
    fmi2Real stopTime)
{
    return guarded(c, "fmi2SetupExperiment", [&](Fmi2Component& component) {
        return component.slave->SetupExperiment(
            startTime,
            stopTimeDefined ? std::optional(stopTime) : std::nullopt,
            toleranceDefined ? std::optional(tolerance) : std::nullopt);
    });
}


fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return guarded(c, "fmi2EnterInitializationMode", [&](Fmi2Component& component) {
        return component.slave->EnterInitializationMode();
    });
}


fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return guarded(c, "fmi2ExitInitializationMode", [&](Fmi2Component& component) {
        return component.slave->ExitInitializationMode();
    });
}


fmi2Status fmi2Terminate(fmi2Component c)
{
    return guarded(c, "fmi2Terminate", [&](Fmi2Component& component) {
        return component.slave->Terminate();
    });
}


fmi2Status fmi2Reset(fmi2Component c)
{
    return guarded(c, "fmi2Reset", [&](Fmi2Component& component) {
        return component.slave->Reset();
    });
}


fmi2Status fmi2GetReal(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    fmi2Real value[])
{
    return guarded(c, "fmi2GetReal", [&](Fmi2Component& component) {
        return component.slave->GetReal(vr, nvr, value);
    });
}

fmi2Status fmi2GetInteger(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    fmi2Integer value[])
{
    return guarded(c, "fmi2GetInteger", [&](Fmi2Component& component) {
        return component.slave->GetInteger(vr, nvr, value);
    });
}

fmi2Status fmi2GetBoolean(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    fmi2Boolean value[])
{
    return guarded(c, "fmi2GetBoolean", [&](Fmi2Component& component) {
        return component.slave->GetBoolean(vr, nvr, value);
    });
}

fmi2Status fmi2GetString(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    fmi2String value[])
{
    return guarded(c, "fmi2GetString", [&](Fmi2Component& component) {
        return component.slave->GetString(vr, nvr, value);
    });
}


fmi2Status fmi2SetReal(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    const fmi2Real value[])
{
    return guarded(c, "fmi2SetReal", [&](Fmi2Component& component) {
        return component.slave->SetReal(vr, nvr, value);
    });
}

fmi2Status fmi2SetInteger(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    const fmi2Integer value[])
{
    return guarded(c, "fmi2SetInteger", [&](Fmi2Component& component) {
        return component.slave->SetInteger(vr, nvr, value);
    });
}

fmi2Status fmi2SetBoolean(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    const fmi2Boolean value[])
{
    return guarded(c, "fmi2SetBoolean", [&](Fmi2Component& component) {
        return component.slave->SetBoolean(vr, nvr, value);
    });
}

fmi2Status fmi2SetString(
    fmi2Component c,
    const fmi2ValueReference vr[],
    size_t nvr,
    const fmi2String value[])
{
    return guarded(c, "fmi2SetString", [&](Fmi2Component& component) {
        return component.slave->SetString(vr, nvr, value);
    });
}


fmi2Status fmi2GetFMUstate(
    fmi2Component c,
    fmi2FMUstate* state)
{
    return guarded(c, "fmi2GetFMUstate", [&](Fmi2Component& component) {
        if (state == nullptr) throw pythonfmu::status_error(fmi2Error, "fmi2GetFMUstate: FMUstate is NULL");
        return component.slave->GetFMUstate(*state);
    });
}

fmi2Status fmi2SetFMUstate(
    fmi2Component c,
    fmi2FMUstate state)
{
    return guarded(c, "fmi2SetFMUstate", [&](Fmi2Component& component) {
        return component.slave->SetFMUstate(state);
    });
}

fmi2Status fmi2FreeFMUstate(
    fmi2Component c,
    fmi2FMUstate* state)
{
    return guarded(c, "fmi2FreeFMUstate", [&](Fmi2Component& component) {
        if (state == nullptr) throw pythonfmu::status_error(fmi2Error, "fmi2FreeFMUstate: FMUstate is NULL");
        return component.slave->FreeFMUstate(*state);
    });
}

fmi2Status fmi2SerializedFMUstateSize(
    fmi2Component c,
    fmi2FMUstate state,
    size_t* size)
{
    return guarded(c, "fmi2SerializedFMUstateSize", [&](Fmi2Component& component) {
        if (size == nullptr) throw pythonfmu::status_error(fmi2Error, "fmi2SerializedFMUstateSize: size is NULL");
        *size = component.slave->SerializedFMUstateSize(state);
        return fmi2OK;
    });
}

fmi2Status fmi2SerializeFMUstate(
    fmi2Component c,
    fmi2FMUstate state,
    fmi2Byte bytes[],
    size_t size)
{
    return guarded(c, "fmi2SerializeFMUstate", [&](Fmi2Component& component) {
        return component.slave->SerializeFMUstate(state, bytes, size);
    });
}

fmi2Status fmi2DeSerializeFMUstate(
    fmi2Component c,
    const fmi2Byte bytes[],
    size_t size,
    fmi2FMUstate* state)
{
    return guarded(c, "fmi2DeSerializeFMUstate", [&](Fmi2Component& component) {
        if (state == nullptr) throw pythonfmu::status_error(fmi2Error, "fmi2DeSerializeFMUstate: FMUstate is NULL");
        return component.slave->DeSerializeFMUstate(bytes, size, *state);
    });
}


fmi2Status fmi2GetDirectionalDerivative(
    fmi2Component c,
    const fmi2ValueReference[],
    size_t,
    const fmi2ValueReference[],
    size_t,
    const fmi2Real[],
    fmi2Real[])
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    component->logger->log(
        fmi2Error,
        "cppfmu",
        "FMI function not supported: fmi2GetDirectionalDerivative");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(
    fmi2Component c,
    const fmi2ValueReference[],
    size_t,
    const fmi2Integer[],
    const fmi2Real[])
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    component->logger->log(
        fmi2Error,
        "cppfmu",
        "FMI function not supported: fmi2SetRealInputDerivatives");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(
    fmi2Component c,
    const fmi2ValueReference[],
    size_t,
    const fmi2Integer[],
    fmi2Real[])
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    component->logger->log(
        fmi2Error,
        "cppfmu",
        "FMI function not supported: fmiGetRealOutputDerivatives");
    return fmi2Error;
}

fmi2Status fmi2DoStep(
    fmi2Component c,
    fmi2Real currentCommunicationPoint,
    fmi2Real communicationStepSize,
    fmi2Boolean /*noSetFMUStatePriorToCurrentPoint*/)
{
    return guarded(c, "fmi2DoStep", [&](Fmi2Component& component) {
        const auto status = component.slave->DoStep(currentCommunicationPoint, communicationStepSize);
        if (status == fmi2OK || status == fmi2Warning) {
            component.lastSuccessfulTime = currentCommunicationPoint + communicationStepSize;
            component.wantsToTerminate = false;
        } else if (status == fmi2Discard) {
            component.lastSuccessfulTime = currentCommunicationPoint;
            component.wantsToTerminate = true;
        }
        return status;
    });
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    component->logger->log(
        fmi2Error,
        "FMI function not supported: fmi2CancelStep");
    return fmi2Error;
}


/* Inquire slave status */
fmi2Status fmi2GetStatus(
    fmi2Component c,
    const fmi2StatusKind,
    fmi2Status*)
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    component->logger->log(
        fmi2Error,
        "FMI function not supported: fmi2GetStatus");
    return fmi2Error;
}

fmi2Status fmi2GetRealStatus(
    fmi2Component c,
    const fmi2StatusKind s,
    fmi2Real* value)
{
    const auto component = lookup(c);
    if (component == nullptr || value == nullptr) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = component->lastSuccessfulTime;
        return fmi2OK;
    } else {
        component->logger->log(
            fmi2Discard,
            "Invalid status inquiry for fmi2GetRealStatus");
        return fmi2Discard;
    }
}

fmi2Status fmi2GetIntegerStatus(
    fmi2Component c,
    const fmi2StatusKind,
    fmi2Integer*)
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    component->logger->log(
        fmi2Discard,
        "FMI function not supported: fmi2GetIntegerStatus");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(
    fmi2Component c,
    const fmi2StatusKind s,
    fmi2Boolean* value)
{
    const auto component = lookup(c);
    if (component == nullptr || value == nullptr) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = component->wantsToTerminate ? fmi2True : fmi2False;
        return fmi2OK;
    }
    component->logger->log(
        fmi2Discard, "FMI function not supported: fmi2GetBooleanStatus");
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(
    fmi2Component c,
    const fmi2StatusKind,
    fmi2String*)
{
    const auto component = lookup(c);
    if (component == nullptr) return fmi2Error;
    component->logger->log(
        fmi2Discard, "FMI function not supported: fmi2GetStringStatus");
    return fmi2Discard;
}
}
