# rltsc_torch_cxx_standard(OUT include_dir...): the C++ standard that these
# libtorch headers require, read from ATen/ATen.h's own "#error C++NN or later
# ..." line; 17 where no header says more. PyTorch 2.12 on asks for C++20, and
# its TorchConfig sets CXX_STANDARD on the imported target only, which does not
# reach the targets that link it. Debian 12's libtorch 1.13 says C++14.
function(rltsc_torch_cxx_standard out)
  set(standard 17)
  foreach(dir IN LISTS ARGN)
    if(EXISTS "${dir}/ATen/ATen.h")
      file(STRINGS "${dir}/ATen/ATen.h" lines REGEX "^#error C\\+\\+[0-9]+ or later compatible compiler")
      foreach(line IN LISTS lines)
        string(REGEX REPLACE "^#error C\\+\\+([0-9]+) .*" "\\1" asked "${line}")
        if(asked GREATER standard)
          set(standard ${asked})
        endif()
      endforeach()
    endif()
  endforeach()
  set(${out} ${standard} PARENT_SCOPE)
endfunction()
