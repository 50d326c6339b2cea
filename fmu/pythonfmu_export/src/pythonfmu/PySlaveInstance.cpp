
#include "fmu_except.hpp"

#include "pythonfmu/Logger.hpp"
#include "pythonfmu/PyState.hpp"
#include "pythonfmu/SlaveInstance.hpp"

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <regex>
#include <sstream>
#include <string>
#include <unordered_set>
#include <utility>

using namespace pythonfmu;

namespace
{
std::string getline(const std::filesystem::path& fileName)
{
    std::string line;
    std::ifstream infile(fileName);
    std::getline(infile, line);
    return line;
}

PyObject* findClass(const std::string& resources, const std::string& moduleName)
{
    // Initialize the Python interpreter
    std::string filename = resources + "/" + moduleName + ".py";
    std::string deepestFile;
    int deepestChain = 0;

    // Read and execute the Python file
    std::ifstream file;
    file.open(filename);

    if (!file.is_open()) {
        return nullptr;
    }

    std::stringstream fileContents;
    std::string line;

    while (std::getline(file, line)) {
        fileContents << line << "\n";
    }

    // Compile python code so classes are added to the namespace
    PyObject* pyModule = PyImport_ImportModule(moduleName.c_str());

    if (pyModule == nullptr) {
        return nullptr;
    }
    PyObject* pGlobals = PyModule_GetDict(pyModule);
    PyObject* pLocals = PyDict_New();
    PyObject* pCode = Py_CompileString(fileContents.str().c_str(), moduleName.c_str(), Py_file_input);

    if (pCode != nullptr) {
        PyObject* pResult = PyEval_EvalCode(pCode, pGlobals, pLocals);
        Py_XDECREF(pResult);
    } else {
        PyErr_Print(); // Handle compilation error
        Py_Finalize();
        Py_DECREF(pGlobals);
        Py_DECREF(pyModule);
        Py_DECREF(pLocals);
        Py_DECREF(pCode);
        file.close();
        return nullptr;
    }

    fileContents.clear();
    PyObject *key, *value;
    Py_ssize_t pos = 0;

    while (PyDict_Next(pLocals, &pos, &key, &value)) {
        // Check if element in namespace is a class
        if (!PyType_Check(value)) {
            continue;
        }

        PyObject* pMroAttribute = PyObject_GetAttrString(value, "__mro__");

        if (pMroAttribute != nullptr && PySequence_Check(pMroAttribute)) {
            std::regex pattern("<class '[^']+\\.([^']+)'");
            PyObject* pMROList = PySequence_List(pMroAttribute);

            for (Py_ssize_t i = 0; i < PyList_Size(pMROList); ++i) {
                PyObject* pItem = PyList_GetItem(pMROList, i);
                std::smatch match;
                const char* className = PyBytes_AsString(PyUnicode_AsUTF8String(PyObject_Repr(pItem)));

                std::string str(className);
                const bool isMatch = std::regex_search(str, match, pattern);

                // If regex match is successfull, and found Fmi2Slave at the deepest level then update state
                if (isMatch && i > deepestChain && match[1] == "Fmi2Slave") {
                    deepestFile = PyBytes_AsString(PyUnicode_AsUTF8String(key));
                    deepestChain = i;
                }
            }
        }
        Py_DECREF(pMroAttribute);
    }

    PyObject* pyClassName = Py_BuildValue("s", deepestFile.c_str());
    PyObject* pyClass = PyObject_GetAttr(pyModule, pyClassName);

    // Clean up Python objects
    Py_DECREF(pCode);
    Py_DECREF(pLocals);
    Py_DECREF(pyModule);
    Py_DECREF(pGlobals);
    file.close();
    Py_DECREF(pyClassName);
    return pyClass;
}

// blade-sim patch: the GIL is released on every way out (a RAII guard), also when a call throws; upstream released
// it by hand in handle_py_exception before throwing.
class GilGuard
{
public:
    GilGuard()
        : state_(PyGILState_Ensure())
    { }
    ~GilGuard() { PyGILState_Release(state_); }
    GilGuard(const GilGuard&) = delete;
    GilGuard& operator=(const GilGuard&) = delete;

private:
    PyGILState_STATE state_;
};

template<class F>
auto py_safe_run(F&& f) -> decltype(f())
{
    GilGuard gil;
    return f();
}

// The UTF-8 text of a Python object's str() ("" if it has none); never fails, never leaves an exception set.
std::string pyText(PyObject* obj)
{
    std::string out;
    if (obj == nullptr) return out;
    PyObject* s = PyObject_Str(obj);
    if (s != nullptr) {
        PyObject* b = PyUnicode_AsEncodedString(s, "utf-8", "backslashreplace");
        if (b != nullptr) {
            const char* c = PyBytes_AsString(b);
            if (c != nullptr) out = c;
            Py_DECREF(b);
        }
        Py_DECREF(s);
    }
    PyErr_Clear();
    return out;
}

// The status that a Python method's result stands for: None -> fmi2OK, an int (not a bool) in [0, 4] -> that
// status, anything else -> fmi2OK (upstream ignored the results of these methods).
fmi2Status resultStatus(PyObject* r)
{
    if (r != nullptr && PyLong_Check(r) && !PyBool_Check(r)) {
        const long v = PyLong_AsLong(r);
        PyErr_Clear();
        if (v >= fmi2OK && v <= fmi2Fatal) return static_cast<fmi2Status>(v);
    }
    return fmi2OK;
}

} // namespace

class PySlaveInstance : public SlaveInstance
{
public:
    explicit PySlaveInstance(fmu_data data)
        : data_(std::move(data))
    {
        py_safe_run([this]() {
            // Append resources path to python sys path
            PyObject* sys_module = PyImport_ImportModule("sys");
            if (sys_module == nullptr) {
                handle_fatal_exception("[ctor] PyImport_ImportModule");
            }
            PyObject* sys_path = PyObject_GetAttrString(sys_module, "path");
            Py_DECREF(sys_module);
            if (sys_path == nullptr) {
                handle_fatal_exception("[ctor] PyObject_GetAttrString");
            }
            PyObject* entry = PyUnicode_FromString(resourceLocation().c_str());
            int success = entry == nullptr ? -1 : PyList_Insert(sys_path, 0, entry);
            Py_XDECREF(entry); // PyList_Insert does not steal the reference (upstream leaked it)

            Py_DECREF(sys_path);
            if (success != 0) {
                handle_fatal_exception("[ctor] PyList_Insert");
            }

            std::string moduleName = getline(resourceLocation() + "/slavemodule.txt");

            pClass_ = findClass(resourceLocation(), moduleName);
            if (pClass_ == nullptr) {
                handle_fatal_exception("[ctor] findClass");
            }

            initialize();
        });
    }

    void clearLogBuffer() const
    {
        // blade-sim patch: every Python call checked (a message that is not text, an encoding error: never a
        // NULL dereference), an exception pending on entry kept for the caller
        PyObject *pType, *pValue, *pTraceback;
        PyErr_Fetch(&pType, &pValue, &pTraceback);
        clearLogStrBuffer();

        if (pMessages_ != nullptr && PyList_Check(pMessages_)) {
            const auto size = PyList_Size(pMessages_);
            for (Py_ssize_t i = 0; i < size; i++) {
                PyObject* msg = PyList_GetItem(pMessages_, i);
                if (msg == nullptr) break;

                PyObject* msgAttr = PyObject_GetAttrString(msg, "msg");
                PyObject* categoryAttr = PyObject_GetAttrString(msg, "category");
                PyObject* statusAttr = PyObject_GetAttrString(msg, "status");

                long statusValue = statusAttr != nullptr ? PyLong_AsLong(statusAttr) : fmi2OK;
                if (statusValue < fmi2OK || statusValue > fmi2Fatal) statusValue = fmi2OK;
                PyErr_Clear();
                const std::string text = pyText(msgAttr);
                const std::string category = (categoryAttr != nullptr && categoryAttr != Py_None) ?
                    pyText(categoryAttr) : std::string(statusCategory(static_cast<fmi2Status>(statusValue)));
                Py_XDECREF(msgAttr);
                Py_XDECREF(categoryAttr);
                Py_XDECREF(statusAttr);
                PyErr_Clear();

                log(static_cast<fmi2Status>(statusValue), category, text);
            }
            PyList_SetSlice(pMessages_, 0, size, nullptr);
            PyErr_Clear();
        }
        PyErr_Restore(pType, pValue, pTraceback);
    }

    void initialize()
    {
        Py_XDECREF(pInstance_);
        Py_XDECREF(pMessages_);
        pInstance_ = nullptr;
        pMessages_ = nullptr;

        PyObject* args = PyTuple_New(0);
        PyObject* kwargs = Py_BuildValue("{ss,ss,sn,si}",
            "instance_name", data_.instanceName.c_str(),
            "resources", data_.resourceLocation.c_str(),
            "logger", data_.fmiLogger,
            "visible", data_.visible);
        pInstance_ = (args != nullptr && kwargs != nullptr) ? PyObject_Call(pClass_, args, kwargs) : nullptr;
        Py_XDECREF(args);
        Py_XDECREF(kwargs);
        if (pInstance_ == nullptr) {
            handle_fatal_exception("[initialize] PyObject_Call");
        }
        pMessages_ = PyObject_CallMethod(pInstance_, "_get_log_queue", nullptr);
        if (pMessages_ == nullptr) {
            handle_fatal_exception("[initialize] _get_log_queue");
        }
    }

    fmi2Status SetupExperiment(double startTime, std::optional<double> stop, std::optional<double> tolerance) override
    {
        return py_safe_run([this, startTime, stop, tolerance]() {
            PyObject* pyStop = stop ? Py_BuildValue("d", *stop) : (Py_INCREF(Py_None), Py_None);
            PyObject* pyTol = tolerance ? Py_BuildValue("d", *tolerance) : (Py_INCREF(Py_None), Py_None);

            auto f = PyObject_CallMethod(pInstance_, "setup_experiment", "(dOO)", startTime, pyStop, pyTol);

            Py_XDECREF(pyStop);
            Py_XDECREF(pyTol);
            return finish(f, "fmi2SetupExperiment");
        });
    }

    fmi2Status EnterInitializationMode() override
    {
        return py_safe_run([this]() {
            return finish(PyObject_CallMethod(pInstance_, "enter_initialization_mode", nullptr),
                "fmi2EnterInitializationMode");
        });
    }

    fmi2Status ExitInitializationMode() override
    {
        return py_safe_run([this]() {
            return finish(PyObject_CallMethod(pInstance_, "exit_initialization_mode", nullptr),
                "fmi2ExitInitializationMode");
        });
    }

    fmi2Status Step(double currentTime, double stepSize) override
    {
        return py_safe_run([this, currentTime, stepSize]() {
            auto f = PyObject_CallMethod(pInstance_, "do_step", "(dd)", currentTime, stepSize);
            if (f == nullptr) {
                handle_py_exception("fmi2DoStep");
            }
            // True: fmi2OK, False: fmi2Discard (upstream); an int: that status (blade-sim patch)
            fmi2Status status;
            if (PyBool_Check(f) || !PyLong_Check(f)) {
                const int truth = PyObject_IsTrue(f);
                PyErr_Clear();
                status = truth == 1 ? fmi2OK : fmi2Discard;
            } else {
                status = resultStatus(f);
            }
            Py_DECREF(f);
            clearLogBuffer();
            return status;
        });
    }

    fmi2Status Reset() override
    {
        return py_safe_run([this]() {
            // blade-sim patch: the slave's own reset() when it has one (the instance keeps its identity, its log
            // queue and what it holds open); upstream made a new Python instance without ending the old one
            if (PyObject_HasAttrString(pInstance_, "reset")) {
                return finish(PyObject_CallMethod(pInstance_, "reset", nullptr), "fmi2Reset");
            }
            initialize();
            return fmi2OK;
        });
    }

    fmi2Status Terminate() override
    {
        return py_safe_run([this]() {
            return finish(PyObject_CallMethod(pInstance_, "terminate", nullptr), "fmi2Terminate");
        });
    }

    fmi2Status SetReal(const fmi2ValueReference* vr, std::size_t nvr, const fmi2Real* values) override
    {
        checkArrays("fmi2SetReal", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            PyObject* vrs = valueReferences(vr, nvr);
            PyObject* refs = PyList_New(nvr);
            for (std::size_t i = 0; refs != nullptr && i < nvr; i++) {
                PyList_SetItem(refs, i, PyFloat_FromDouble(values[i]));
            }
            return callSetter("set_real", "fmi2SetReal", vrs, refs);
        });
    }

    fmi2Status SetInteger(const fmi2ValueReference* vr, std::size_t nvr, const fmi2Integer* values) override
    {
        checkArrays("fmi2SetInteger", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            PyObject* vrs = valueReferences(vr, nvr);
            PyObject* refs = PyList_New(nvr);
            for (std::size_t i = 0; refs != nullptr && i < nvr; i++) {
                PyList_SetItem(refs, i, PyLong_FromLong(values[i]));
            }
            return callSetter("set_integer", "fmi2SetInteger", vrs, refs);
        });
    }

    fmi2Status SetBoolean(const fmi2ValueReference* vr, std::size_t nvr, const fmi2Boolean* values) override
    {
        checkArrays("fmi2SetBoolean", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            PyObject* vrs = valueReferences(vr, nvr);
            PyObject* refs = PyList_New(nvr);
            for (std::size_t i = 0; refs != nullptr && i < nvr; i++) {
                PyList_SetItem(refs, i, PyBool_FromLong(values[i]));
            }
            return callSetter("set_boolean", "fmi2SetBoolean", vrs, refs);
        });
    }

    fmi2Status SetString(const fmi2ValueReference* vr, std::size_t nvr, fmi2String const* values) override
    {
        checkArrays("fmi2SetString", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            PyObject* vrs = valueReferences(vr, nvr);
            PyObject* refs = PyList_New(nvr);
            for (std::size_t i = 0; refs != nullptr && i < nvr; i++) {
                // blade-sim patch: a NULL string is None and text that is not UTF-8 its bytes, for the slave to
                // refuse by name; upstream put NULL into the list (Py_BuildValue failed) and the call went on
                PyObject* item;
                if (values[i] == nullptr) {
                    Py_INCREF(Py_None);
                    item = Py_None;
                } else {
                    const std::size_t n = std::strlen(values[i]);
                    item = PyUnicode_DecodeUTF8(values[i], static_cast<Py_ssize_t>(n), "strict");
                    if (item == nullptr) {
                        PyErr_Clear();
                        item = PyBytes_FromStringAndSize(values[i], static_cast<Py_ssize_t>(n));
                    }
                }
                PyList_SetItem(refs, i, item);
            }
            return callSetter("set_string", "fmi2SetString", vrs, refs);
        });
    }

    fmi2Status GetReal(const fmi2ValueReference* vr, std::size_t nvr, fmi2Real* values) const override
    {
        checkArrays("fmi2GetReal", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            PyObject* refs = callGetter("get_real", "fmi2GetReal", vr, nvr);
            for (std::size_t i = 0; i < nvr; i++) {
                const double v = PyFloat_AsDouble(PyList_GetItem(refs, i));
                if (v == -1.0 && PyErr_Occurred()) {
                    Py_DECREF(refs);
                    handle_py_exception("fmi2GetReal");
                }
                values[i] = v;
            }
            Py_DECREF(refs);
            clearLogBuffer();
            return fmi2OK;
        });
    }

    fmi2Status GetInteger(const fmi2ValueReference* vr, std::size_t nvr, fmi2Integer* values) const override
    {
        checkArrays("fmi2GetInteger", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            PyObject* refs = callGetter("get_integer", "fmi2GetInteger", vr, nvr);
            for (std::size_t i = 0; i < nvr; i++) {
                const long v = PyLong_AsLong(PyList_GetItem(refs, i));
                if ((v == -1 && PyErr_Occurred()) || v < INT32_MIN || v > INT32_MAX) {
                    Py_DECREF(refs);
                    if (PyErr_Occurred()) handle_py_exception("fmi2GetInteger");
                    throw status_error(fmi2Error, "fmi2GetInteger: a value does not fit an fmi2Integer");
                }
                values[i] = static_cast<fmi2Integer>(v);
            }
            Py_DECREF(refs);
            clearLogBuffer();
            return fmi2OK;
        });
    }

    fmi2Status GetBoolean(const fmi2ValueReference* vr, std::size_t nvr, fmi2Boolean* values) const override
    {
        checkArrays("fmi2GetBoolean", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            PyObject* refs = callGetter("get_boolean", "fmi2GetBoolean", vr, nvr);
            for (std::size_t i = 0; i < nvr; i++) {
                const int v = PyObject_IsTrue(PyList_GetItem(refs, i));
                if (v < 0) {
                    Py_DECREF(refs);
                    handle_py_exception("fmi2GetBoolean");
                }
                values[i] = v ? fmi2True : fmi2False;
            }
            Py_DECREF(refs);
            clearLogBuffer();
            return fmi2OK;
        });
    }

    fmi2Status GetString(const fmi2ValueReference* vr, std::size_t nvr, fmi2String* values) const override
    {
        checkArrays("fmi2GetString", vr, values, nvr);
        return py_safe_run([this, &vr, nvr, &values]() {
            clearStrBuffer();
            PyObject* refs = callGetter("get_string", "fmi2GetString", vr, nvr);
            for (std::size_t i = 0; i < nvr; i++) {
                PyObject* item = PyList_GetItem(refs, i);
                PyObject* value = (item != nullptr && PyUnicode_Check(item)) ?
                    PyUnicode_AsEncodedString(item, "utf-8", "backslashreplace") : nullptr;
                if (value == nullptr) {
                    Py_DECREF(refs);
                    if (PyErr_Occurred()) handle_py_exception("fmi2GetString");
                    throw status_error(fmi2Error, "fmi2GetString: the slave returned a value that is not a string");
                }
                values[i] = PyBytes_AsString(value);
                strBuffer.emplace_back(value);
            }
            Py_DECREF(refs);
            clearLogBuffer();
            return fmi2OK;
        });
    }

    // blade-sim patch: the FMU states are Python objects that this instance made and keeps in states_ until they
    // are freed; any other pointer (another instance's, a freed one, garbage) is refused with fmi2Error before it
    // is used. A state given to fmi2GetFMUstate/fmi2DeSerializeFMUstate is replaced (FMI: *FMUstate re-used).
    fmi2Status GetFMUstate(fmi2FMUstate& state) override
    {
        return py_safe_run([this, &state]() {
            auto f = PyObject_CallMethod(pInstance_, "_get_fmu_state", nullptr);
            if (f == nullptr) {
                handle_py_exception("fmi2GetFMUstate");
            }
            adopt(state, f);
            clearLogBuffer();
            return fmi2OK;
        });
    }

    fmi2Status SetFMUstate(const fmi2FMUstate& state) override
    {
        return py_safe_run([this, &state]() {
            auto pyState = known(state, "fmi2SetFMUstate");
            return finish(PyObject_CallMethod(pInstance_, "_set_fmu_state", "(O)", pyState), "fmi2SetFMUstate");
        });
    }

    fmi2Status FreeFMUstate(fmi2FMUstate& state) override
    {
        return py_safe_run([this, &state]() {
            if (state == nullptr) return fmi2OK; // FMI: a NULL state is ignored
            auto pyState = known(state, "fmi2FreeFMUstate");
            states_.erase(pyState);
            Py_DECREF(pyState);
            state = nullptr;
            return fmi2OK;
        });
    }

    size_t SerializedFMUstateSize(const fmi2FMUstate& state) override
    {
        return py_safe_run([this, &state]() {
            PyObject* b = stateBytes(state, "fmi2SerializedFMUstateSize");
            const size_t size = static_cast<size_t>(PyBytes_Size(b));
            Py_DECREF(b);
            clearLogBuffer();
            return size;
        });
    }

    fmi2Status SerializeFMUstate(const fmi2FMUstate& state, fmi2Byte* bytes, size_t size) override
    {
        return py_safe_run([this, &state, &bytes, size]() {
            PyObject* b = stateBytes(state, "fmi2SerializeFMUstate");
            const size_t n = static_cast<size_t>(PyBytes_Size(b));
            if (bytes == nullptr || size < n) {
                Py_DECREF(b);
                throw status_error(fmi2Error, "fmi2SerializeFMUstate: a buffer of " + std::to_string(size) +
                    " bytes, the state needs " + std::to_string(n) + " (fmi2SerializedFMUstateSize)");
            }
            std::memcpy(bytes, PyBytes_AsString(b), n);
            Py_DECREF(b);
            clearLogBuffer();
            return fmi2OK;
        });
    }

    fmi2Status DeSerializeFMUstate(const fmi2Byte bytes[], size_t size, fmi2FMUstate& state) override
    {
        return py_safe_run([this, &bytes, size, &state]() {
            if (bytes == nullptr && size > 0) {
                throw status_error(fmi2Error, "fmi2DeSerializeFMUstate: serializedState is NULL");
            }
            if (size > static_cast<size_t>(PY_SSIZE_T_MAX)) {
                throw status_error(fmi2Error, "fmi2DeSerializeFMUstate: size " + std::to_string(size) + " too large");
            }
            PyObject* pyStateBytes = PyBytes_FromStringAndSize(bytes, static_cast<Py_ssize_t>(size));
            if (pyStateBytes == nullptr) {
                handle_py_exception("fmi2DeSerializeFMUstate");
            }
            // blade-sim patch: called on the instance (which checks that the state is its model's), not the class
            PyObject* pyState = PyObject_CallMethod(pInstance_, "_fmu_state_from_bytes", "(O)", pyStateBytes);
            Py_DECREF(pyStateBytes);
            if (pyState == nullptr) {
                handle_py_exception("fmi2DeSerializeFMUstate");
            }
            adopt(state, pyState);
            clearLogBuffer();
            return fmi2OK;
        });
    }

    ~PySlaveInstance() override
    {
        py_safe_run([this]() {
            // blade-sim patch: the slave's free_instance() when it has one (it closes what it holds open, e.g. a
            // recording, when the host frees the instance without fmi2Terminate), and the states not freed
            if (pInstance_ != nullptr && PyObject_HasAttrString(pInstance_, "free_instance")) {
                PyObject* f = PyObject_CallMethod(pInstance_, "free_instance", nullptr);
                Py_XDECREF(f);
                PyErr_Clear();
            }
            for (PyObject* s : states_) {
                Py_DECREF(s);
            }
            states_.clear();
            cleanPyObject();
        });
    }

private:
    fmu_data data_;

    PyObject* pClass_{};
    PyObject* pInstance_{};
    PyObject* pMessages_{};
    std::unordered_set<PyObject*> states_;

    mutable std::vector<PyObject*> strBuffer;
    mutable std::vector<PyObject*> logStrBuffer;

    std::string resourceLocation() const
    {
        return data_.resourceLocation;
    }

    void log(fmi2Status s, const std::string& message) const
    {
        data_.fmiLogger->log(s, message);
    }

    void log(fmi2Status s, const std::string& category, const std::string& message) const
    {
        data_.fmiLogger->log(s, category, message);
    }

    template<class T>
    static void checkArrays(const char* what, const fmi2ValueReference* vr, const T* values, std::size_t nvr)
    {
        if (nvr > 0 && (vr == nullptr || values == nullptr)) {
            throw status_error(fmi2Error, std::string(what) + ": vr or value is NULL with nvr = " + std::to_string(nvr));
        }
    }

    // the value references as a list of Python ints (unsigned: upstream's "i" made 4294967295 into -1)
    static PyObject* valueReferences(const fmi2ValueReference* vr, std::size_t nvr)
    {
        PyObject* vrs = PyList_New(static_cast<Py_ssize_t>(nvr));
        for (std::size_t i = 0; vrs != nullptr && i < nvr; i++) {
            PyList_SetItem(vrs, static_cast<Py_ssize_t>(i), PyLong_FromUnsignedLong(vr[i]));
        }
        return vrs;
    }

    // a method's result: its status (see resultStatus), or the exception it raised thrown as status_error
    fmi2Status finish(PyObject* f, const char* what) const
    {
        if (f == nullptr) {
            handle_py_exception(what);
        }
        const fmi2Status status = resultStatus(f);
        Py_DECREF(f);
        clearLogBuffer();
        return status;
    }

    fmi2Status callSetter(const char* method, const char* what, PyObject* vrs, PyObject* refs) const
    {
        if (vrs == nullptr || refs == nullptr || PyErr_Occurred()) {
            Py_XDECREF(vrs);
            Py_XDECREF(refs);
            handle_py_exception(what);
        }
        auto f = PyObject_CallMethod(pInstance_, method, "(OO)", vrs, refs);
        Py_DECREF(vrs);
        Py_DECREF(refs);
        return finish(f, what);
    }

    // the getter's result, checked to be a list of nvr values (a new reference)
    PyObject* callGetter(const char* method, const char* what, const fmi2ValueReference* vr, std::size_t nvr) const
    {
        PyObject* vrs = valueReferences(vr, nvr);
        if (vrs == nullptr) {
            handle_py_exception(what);
        }
        auto refs = PyObject_CallMethod(pInstance_, method, "(O)", vrs);
        Py_DECREF(vrs);
        if (refs == nullptr) {
            handle_py_exception(what);
        }
        if (!PyList_Check(refs) || PyList_Size(refs) != static_cast<Py_ssize_t>(nvr)) {
            Py_DECREF(refs);
            clearLogBuffer();
            throw status_error(fmi2Error, std::string(what) + ": the slave's " + method + " did not return a list of " +
                std::to_string(nvr) + " values");
        }
        return refs;
    }

    PyObject* known(const fmi2FMUstate& state, const char* what) const
    {
        auto pyState = reinterpret_cast<PyObject*>(state);
        if (state == nullptr || states_.count(pyState) == 0) {
            throw status_error(fmi2Error, std::string(what) + ": not an FMU state of this instance (never made by it, "
                "or already freed)");
        }
        return pyState;
    }

    void adopt(fmi2FMUstate& state, PyObject* pyState)
    {
        auto old = reinterpret_cast<PyObject*>(state);
        if (old != nullptr && states_.count(old) != 0) {
            states_.erase(old);
            Py_DECREF(old);
        }
        states_.insert(pyState);
        state = reinterpret_cast<fmi2FMUstate>(pyState);
    }

    // the serialized state (a new reference to bytes)
    PyObject* stateBytes(const fmi2FMUstate& state, const char* what) const
    {
        auto pyState = known(state, what);
        PyObject* b = PyObject_CallMethod(pInstance_, "_fmu_state_to_bytes", "(O)", pyState);
        if (b == nullptr) {
            handle_py_exception(what);
        }
        if (!PyBytes_Check(b)) {
            Py_DECREF(b);
            throw status_error(fmi2Error, std::string(what) + ": the slave's _fmu_state_to_bytes did not return bytes");
        }
        return b;
    }

    void clearStrBuffer() const
    {
        if (!strBuffer.empty()) {
            for (auto obj : strBuffer) {
                Py_DECREF(obj);
            }
            strBuffer.clear();
        }
    }

    void clearLogStrBuffer() const
    {
        if (!logStrBuffer.empty()) {
            for (auto obj : logStrBuffer) {
                Py_DECREF(obj);
            }
            logStrBuffer.clear();
        }
    }

    void cleanPyObject() const
    {
        clearLogBuffer();
        clearLogStrBuffer();
        clearStrBuffer();
        Py_XDECREF(pClass_);
        Py_XDECREF(pInstance_);
        Py_XDECREF(pMessages_);
    }

    // The pending Python exception as (status, message): the status is the exception's fmi2_status attribute
    // when it has one (fmi2Discard or fmi2Error; the slave's deliberate refusals, their message complete), else
    // fmi2Error with "<what>: <type>: <message>".
    std::pair<fmi2Status, std::string> fetch_exception(const std::string& what) const
    {
        PyObject *pExcType, *pExcValue, *pExcTraceback;
        PyErr_Fetch(&pExcType, &pExcValue, &pExcTraceback);
        PyErr_NormalizeException(&pExcType, &pExcValue, &pExcTraceback);
        fmi2Status status = fmi2Error;
        std::string message;
        PyObject* st = pExcValue != nullptr ? PyObject_GetAttrString(pExcValue, "fmi2_status") : nullptr;
        if (st != nullptr && PyLong_Check(st) && !PyBool_Check(st)) {
            const long v = PyLong_AsLong(st);
            status = v == fmi2Discard ? fmi2Discard : fmi2Error;
            message = pyText(pExcValue);
        } else {
            PyErr_Clear();
            PyObject* name = pExcType != nullptr ? PyObject_GetAttrString(pExcType, "__name__") : nullptr;
            message = what + ": " + (name != nullptr ? pyText(name) : std::string("exception")) + ": " +
                (pExcValue != nullptr ? pyText(pExcValue) : std::string("unknown error"));
            Py_XDECREF(name);
        }
        Py_XDECREF(st);
        PyErr_Clear();
        Py_XDECREF(pExcType);
        Py_XDECREF(pExcValue);
        Py_XDECREF(pExcTraceback);
        return {status, message};
    }

    // blade-sim patch: a Python exception fails the call with fmi2Error (or the exception's fmi2_status) and its
    // message; the instance lives on. Upstream made it fmi2Fatal and also released pClass_, pInstance_ and
    // pMessages_ without clearing them, so that the next call on the instance used freed objects: the crash after
    // two rejected fmi2DeSerializeFMUstate, the segfault of a getReal after a failed doStep.
    [[noreturn]] void handle_py_exception(const std::string& what) const
    {
        auto [status, message] = fetch_exception(what);
        clearLogBuffer(); // what the slave logged before it raised comes first
        throw status_error(status, message);
    }

    // the instance cannot be made (fmi2Instantiate returns NULL): as upstream, without releasing anything
    [[noreturn]] void handle_fatal_exception(const std::string& what) const
    {
        std::string message = "Fatal py exception encountered: " + what;
        if (PyErr_Occurred()) {
            message += "\n" + fetch_exception(what).second;
        }
        throw fatal_error(message);
    }
};

namespace
{

std::mutex pyStateMutex{};
std::shared_ptr<PyState> pyState{};

} // namespace

std::unique_ptr<SlaveInstance> pythonfmu::createInstance(fmu_data data)
{
    {
        auto const ensurePyStateAlive = [&]() {
            auto const lock = std::lock_guard{pyStateMutex};
            if (nullptr == pyState) pyState = std::make_shared<PyState>();
        };

        ensurePyStateAlive();
        auto c = std::make_unique<PySlaveInstance>(data);
        data.pyState = pyState;
        return c;
    }
}


extern "C" {

// The PyState instance owns it's own thread for constructing and destroying the Py* from the same thread.
// Creation of an std::thread increments ref counter of a shared library. So, when the client unloads the library
// the library won't be freed, as std::thread is alive, and the std::thread itself waits for de-initialization request.
// Thus, use DllMain on Windows and __attribute__((destructor)) on Linux for signaling to the PyState about de-initialization.
void finalizePythonInterpreter()
{
    pyState = nullptr;
}
}

namespace
{

#ifdef _WIN32
#    include <windows.h>

BOOL APIENTRY DllMain(HMODULE hModule,
    DWORD ul_reason_for_call,
    LPVOID lpReserved)
{
    switch (ul_reason_for_call) {
        case DLL_PROCESS_ATTACH:
            break;
        case DLL_THREAD_ATTACH:
        case DLL_THREAD_DETACH:
            break;
        case DLL_PROCESS_DETACH:
            finalizePythonInterpreter();
            break;
    }
    return TRUE;
}
#elif defined(__linux__)
__attribute__((destructor)) void onLibraryUnload()
{
    finalizePythonInterpreter();
}
#else
#    error port the code
#endif
} // namespace
